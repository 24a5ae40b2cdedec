// The out-of-core index against the in-memory one: the same nodes, records and columns, bit for
// bit, whatever the subtree size and the selection's collect limit; clouds with ties and duplicates.
#include "engine/out_of_core/out_of_core_index.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <cstring>
#include <filesystem>
#include <random>

using namespace lsproj;
using lsproj::test::make_cloud;

namespace {

std::string temp_dir() {
  const std::string dir = std::string(LSPROJ_TEST_TMP) + "/ooc";
  std::filesystem::create_directories(dir);
  return dir;
}

template <class A, class B>
bool same_bytes(const A& a, const B& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0;
}

bool same_nodes(const SpatialIndex& a, const SpatialIndex& b) {
  if (a.nodes().size() != b.nodes().size()) return false;
  for (std::size_t i = 0; i < a.nodes().size(); ++i) {
    const IndexNode &x = a.nodes()[i], &y = b.nodes()[i];
    if (x.begin != y.begin || x.end != y.end || std::memcmp(x.lo, y.lo, sizeof x.lo) ||
        std::memcmp(x.hi, y.hi, sizeof x.hi) || std::memcmp(x.sum, y.sum, sizeof x.sum) ||
        std::memcmp(x.scatter, y.scatter, sizeof x.scatter) ||
        std::memcmp(x.third, y.third, sizeof x.third) || std::memcmp(&x.fourth, &y.fourth, sizeof x.fourth) ||
        std::memcmp(&x.spread, &y.spread, sizeof x.spread))
      return false;
  }
  return true;
}

void check_same(const Cloud& cloud, const OutOfCoreBuild& how, std::size_t chunk = 1000) {
  const SpatialIndex in_memory(cloud.view(), how.leaf_size);
  PointSpill spill(temp_dir());
  for (std::size_t start = 0; start < cloud.size(); start += chunk) {
    const std::size_t n = std::min(chunk, cloud.size() - start);
    spill.add({cloud.view().x.subspan(start, n), cloud.view().y.subspan(start, n),
               cloud.view().z.subspan(start, n)});
  }
  spill.finish();
  CHECK(same_bytes(spill.columns().x, cloud.view().x));
  OutOfCoreBuildStats stats;
  const SpatialIndex ooc = build_out_of_core_index(spill, how, &stats);
  CHECK(ooc.out_of_core());
  CHECK(stats.subtrees == top_subtrees(ooc, how.subtree_points).size());
  CHECK(same_nodes(in_memory, ooc));
  CHECK(same_bytes(in_memory.order(), ooc.order()));
  CHECK(same_bytes(in_memory.points().x, ooc.points().x));
  CHECK(same_bytes(in_memory.points().y, ooc.points().y));
  CHECK(same_bytes(in_memory.points().z, ooc.points().z));
  CHECK(in_memory.single().stride == ooc.single().stride);
  CHECK(in_memory.single().scale == ooc.single().scale);
  CHECK(same_bytes(in_memory.single().x, ooc.single().x));
  CHECK(same_bytes(in_memory.single().z, ooc.single().z));
  CHECK(in_memory.records().size() == ooc.records().size());
  CHECK(std::memcmp(in_memory.records().data(), ooc.records().data(),
                    in_memory.records().size() * sizeof(kernels::NodeRecord)) == 0);
}

Cloud random_cloud(std::size_t n, unsigned seed, bool ties) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Vec3> pts;
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 p(u(rng), u(rng), 0.1 * u(rng));
    if (ties) p = (p * 8.0).array().round() / 8.0;  // a coarse lattice: many equal coordinates
    pts.push_back(p);
  }
  return make_cloud(pts);
}

}  // namespace

TEST_CASE("out-of-core index: the in-memory index, bit for bit, for any subtree size and collect limit") {
  const Cloud cloud = random_cloud(20000, 1, false);
  for (std::size_t subtree : {std::size_t{1} << 30, std::size_t{5000}, std::size_t{700}, std::size_t{1}}) {
    CAPTURE(subtree);
    check_same(cloud, {subtree, std::size_t{1} << 20, 128});
    check_same(cloud, {subtree, 64, 128});
  }
}

TEST_CASE("out-of-core index: levels selected in groups, chunks read in parallel, scatter in blocks") {
  // 140,000 points are three chunks; leaves of 16 make levels of more nodes than one pass selects
  // (256); a scatter of few counts groups chunks into blocks.
  const Cloud cloud = random_cloud(140000, 4, false);
  OutOfCoreBuild how{300, 64, 16};
  check_same(cloud, how, 50000);
  how.scatter_counts = 1000;
  check_same(cloud, how, 50000);
}

TEST_CASE("out-of-core index: ties, duplicates and one repeated point") {
  check_same(random_cloud(30000, 2, true), {3000, 50, 128});
  check_same(random_cloud(5000, 3, true), {100, 2, 16});
  check_same(make_cloud(std::vector<Vec3>(3000, Vec3(0.5, -2.0, 1e6))), {200, 10, 128});
  check_same(make_cloud({Vec3(1, 2, 3)}), {1, 2, 128});
}
