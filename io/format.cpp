#include "io/format.hpp"

#include "io/e57.hpp"

#include <lsproj/errors.hpp>
#include "io/las.hpp"
#include "io/ply.hpp"
#include "io/xyz.hpp"

#include <algorithm>
#include <cctype>

namespace lsproj::io {

Format format_of(const std::string& path) {
  const auto dot = path.find_last_of('.');
  std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == "ply") return Format::ply;
  if (ext == "xyz" || ext == "txt" || ext == "pts") return Format::xyz;
  if (ext == "csv") return Format::csv;
  if (ext == "las") return Format::las;
  if (ext == "laz") return Format::laz;
  if (ext == "e57") return Format::e57;
  throw InputError(
      path, "", "unknown point-cloud format '." + ext + "' (known: .ply .xyz .txt .pts .csv .las .laz .e57)");
}

std::unique_ptr<ChunkSource> open_source(const std::string& path, const ReadOptions& options) {
  const Format f = format_of(path);
  if (options.scan && f != Format::e57)
    throw UsageError("a scan was asked of " + path + ": only E57 files hold scans");
  switch (f) {
    case Format::ply:
      return open_ply_source(path);
    case Format::xyz:
      return open_xyz_source(path, ' ');
    case Format::csv:
      return open_xyz_source(path, ',');
    case Format::las:
    case Format::laz:  // the LAS reader decodes LASzip point data
      return open_las_source(path);
    case Format::e57:
      return open_e57_source(path, options.scan);
  }
  return nullptr;
}

std::string describe(const Layout& layout) {
  if (const auto* p = std::get_if<PlyLayout>(&layout)) {
    std::string s = p->encoding == PlyEncoding::ascii       ? "PLY ascii"
                    : p->encoding == PlyEncoding::binary_le ? "PLY binary_little_endian"
                                                            : "PLY binary_big_endian";
    for (std::size_t i = 0; i < p->elements.size(); ++i)
      if (i != p->vertex)
        s += ", element " + p->elements[i].name + " x" + std::to_string(p->elements[i].count) + " carried";
    return s;
  }
  if (const auto* x = std::get_if<XyzLayout>(&layout))
    return std::string("text, ") + (x->delimiter == ',' ? "comma" : "whitespace") + "-separated, " +
           std::to_string(x->columns.size()) + " columns" + (x->header ? ", header line" : "") +
           (x->count_line ? ", point count line (PTS)" : "");
  if (const auto* l = std::get_if<LasLayout>(&layout))
    return "LAS 1." + std::to_string(l->version_minor) + " point format " + std::to_string(l->point_format) +
           " (" + std::to_string(l->record_length) + "-byte records)";
  if (const auto* e = std::get_if<E57Layout>(&layout))
    return e->coordinates == E57Layout::Coordinates::scaled    ? "E57, cartesian scaled integers"
           : e->coordinates == E57Layout::Coordinates::float32 ? "E57, cartesian single floats"
                                                               : "E57, cartesian doubles";
  return "unknown";
}

std::unique_ptr<ChunkSink> open_sink(const std::string& path, const Cloud& schema, std::uint64_t count,
                                     const Layout& like, const Bounds& bounds) {
  Format f;
  try {
    f = format_of(path);
  } catch (const InputError& e) {
    throw OutputError(path, "cannot write this format: " + std::string(e.what()));
  }
  switch (f) {
    case Format::ply: {
      const auto* l = std::get_if<PlyLayout>(&like);
      return open_ply_sink(path, l ? *l : ply_layout_for(schema), schema, count);
    }
    case Format::xyz:
    case Format::csv: {
      const auto* l = std::get_if<XyzLayout>(&like);
      const char delimiter = f == Format::csv ? ',' : ' ';
      if (l && l->delimiter == delimiter) return open_xyz_sink(path, *l, schema, count);
      return open_xyz_sink(path, xyz_layout_for(schema, delimiter), schema, count);
    }
    case Format::las:
    case Format::laz: {
      const auto* l = std::get_if<LasLayout>(&like);
      return open_las_sink(path, l ? *l : las_layout_for(schema, bounds, f == Format::laz), schema, count,
                           f == Format::laz);
    }
    case Format::e57:
      return open_e57_sink(path, schema, count, like);
  }
  return nullptr;
}

LoadedCloud read_cloud(const std::string& path, std::size_t chunk_size, const ReadOptions& options) {
  auto source = open_source(path, options);
  LoadedCloud out{source->schema(), {}};
  Cloud chunk = source->schema();
  while (source->read(chunk, chunk_size) > 0) out.cloud.append(chunk);
  out.layout = source->layout();
  return out;
}

void write_chunks(ChunkSink& sink, const Cloud& cloud, std::size_t chunk_size) {
  Cloud chunk = cloud.empty_like();
  for (std::size_t start = 0; start < cloud.size(); start += chunk_size) {
    const std::size_t n = std::min(chunk_size, cloud.size() - start);
    chunk.resize(n);
    std::copy_n(cloud.x.begin() + start, n, chunk.x.begin());
    std::copy_n(cloud.y.begin() + start, n, chunk.y.begin());
    std::copy_n(cloud.z.begin() + start, n, chunk.z.begin());
    for (std::size_t k = 0; k < cloud.attributes.size(); ++k)
      std::memcpy(chunk.attributes[k].raw(0), cloud.attributes[k].raw(start),
                  n * size_of(cloud.attributes[k].type()));
    sink.write(chunk);
  }
  sink.commit();
}

void write_cloud(const std::string& path, const Cloud& cloud, const Layout& like, std::size_t chunk_size) {
  auto sink = open_sink(path, cloud, cloud.size(), like, cloud.bounds());
  write_chunks(*sink, cloud, chunk_size);
}

}  // namespace lsproj::io
