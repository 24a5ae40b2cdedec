// SpatialIndex::save and SpatialIndex::open: an index as files, for a job split into parts that
// run on other machines (ops/plan.hpp). The columns are mapped back read-only; the node tables
// are read into memory. A header names the layout, so files of another build are refused.
#include "engine/index.hpp"
#include "engine/out_of_core/temp_storage.hpp"

#include <lsproj/errors.hpp>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace lsproj {

namespace {

struct IndexHeader {
  char magic[8] = {'L', 'S', 'P', 'I', 'N', 'D', 'E', 'X'};
  std::uint32_t version = 1;
  std::uint32_t node_bytes = sizeof(IndexNode), record_bytes = sizeof(kernels::NodeRecord),
                leaf_bytes = sizeof(kernels::SingleLeaf);
  std::uint64_t points = 0, nodes = 0, first_leaf = 0, single_entries = 0, single_stride = 0;
  double origin[3] = {0, 0, 0};
  double single_scale = 1.0;
};

std::string file_in(const std::string& dir, const char* name) {
  return (std::filesystem::path(dir) / name).string();
}

}  // namespace

void SpatialIndex::save(const std::string& dir) const {
  IndexHeader h;
  h.points = size();
  h.nodes = nodes_.size();
  h.first_leaf = first_leaf_;
  h.single_entries = xs_.size();
  h.single_stride = single_stride_;
  for (int a = 0; a < 3; ++a) h.origin[a] = origin_[a];
  h.single_scale = single_scale_;
  const auto release = [this] { release_pages(); };
  write_whole_file(file_in(dir, "index.header"), &h, sizeof h);
  write_whole_file(file_in(dir, "index.x"), x_.data(), x_.size_bytes(), release);
  write_whole_file(file_in(dir, "index.y"), y_.data(), y_.size_bytes(), release);
  write_whole_file(file_in(dir, "index.z"), z_.data(), z_.size_bytes(), release);
  write_whole_file(file_in(dir, "index.order"), order_.data(), order_.size_bytes(), release);
  write_whole_file(file_in(dir, "index.xs"), xs_.data(), xs_.size_bytes(), release);
  write_whole_file(file_in(dir, "index.ys"), ys_.data(), ys_.size_bytes(), release);
  write_whole_file(file_in(dir, "index.zs"), zs_.data(), zs_.size_bytes(), release);
  write_whole_file(file_in(dir, "index.nodes"), nodes_.data(), nodes_.size_bytes(), release);
  write_whole_file(file_in(dir, "index.records"), records_.data(), records_.size_bytes(), release);
  write_whole_file(file_in(dir, "index.leaves"), single_leaves_.data(), single_leaves_.size_bytes(), release);
}

SpatialIndex SpatialIndex::open(const std::string& dir) {
  const std::string header_path = file_in(dir, "index.header");
  IndexHeader h, expected;
  {
    std::ifstream in(header_path, std::ios::binary);
    if (!in.read(reinterpret_cast<char*>(&h), sizeof h))
      throw InputError(header_path, "", "missing or truncated index header");
  }
  if (std::memcmp(h.magic, expected.magic, sizeof h.magic) != 0 || h.version != expected.version ||
      h.node_bytes != expected.node_bytes || h.record_bytes != expected.record_bytes ||
      h.leaf_bytes != expected.leaf_bytes)
    throw InputError(header_path, "", "not an index of this build of lsproj");
  SpatialIndex ix;
  ix.first_leaf_ = h.first_leaf;
  ix.origin_ = Vec3(h.origin[0], h.origin[1], h.origin[2]);
  ix.single_stride_ = h.single_stride;
  ix.single_scale_ = h.single_scale;
  const auto column = [&](const char* name, std::uint64_t count, std::size_t width) {
    auto m = std::make_shared<MappedBuffer>(MappedBuffer::read_only(file_in(dir, name)));
    if (m->size() != count * width)
      throw InputError(file_in(dir, name), "", "not the size its index header gives");
    ix.owners_.push_back(m);
    ix.mapped_.push_back(m);
    return m;
  };
  ix.x_ = column("index.x", h.points, 8)->as<double>(h.points);
  ix.y_ = column("index.y", h.points, 8)->as<double>(h.points);
  ix.z_ = column("index.z", h.points, 8)->as<double>(h.points);
  ix.order_ = column("index.order", h.points, 4)->as<std::uint32_t>(h.points);
  ix.xs_ = column("index.xs", h.single_entries, 4)->as<float>(h.single_entries);
  ix.ys_ = column("index.ys", h.single_entries, 4)->as<float>(h.single_entries);
  ix.zs_ = column("index.zs", h.single_entries, 4)->as<float>(h.single_entries);
  ix.nodes_ = column("index.nodes", h.nodes, sizeof(IndexNode))->as<IndexNode>(h.nodes);
  ix.records_ =
      column("index.records", h.nodes, sizeof(kernels::NodeRecord))->as<kernels::NodeRecord>(h.nodes);
  ix.single_leaves_ = column("index.leaves", h.nodes - h.first_leaf, sizeof(kernels::SingleLeaf))
                          ->as<kernels::SingleLeaf>(h.nodes - h.first_leaf);
  // The tables index the columns: every range must lie inside them.
  bool sound = !ix.nodes_.empty() && ix.nodes_[0].begin == 0 && ix.nodes_[0].end == h.points &&
               h.first_leaf < h.nodes && (h.single_entries == 0 || h.single_stride > 0);
  for (const IndexNode& nd : ix.nodes_) sound = sound && nd.begin <= nd.end && nd.end <= h.points;
  for (const kernels::SingleLeaf& leaf : ix.single_leaves_)
    sound =
        sound && (h.single_entries == 0 || std::uint64_t{leaf.begin} + h.single_stride <= h.single_entries);
  if (!sound) throw InputError(header_path, "", "the node tables do not match the columns");
  ix.release_pages();
  return ix;
}

}  // namespace lsproj
