// Normals (spec §5.2): the self-projection direction against the direct evaluation, PCA of working
// sets, MST orientation on closed and open shapes, components, and thread independence.
#include "engine/lsp.hpp"
#include "engine/spacing.hpp"
#include "ops/normals.hpp"
#include "ops/synthetic.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace lsproj;

namespace {

EngineParams defaults_for(const Cloud& c) {
  return resolve(Params{}, estimate_spacing(c.view()));
}

// Fraction of points whose normal points away from the origin (the outside of a sphere about it).
double outward_fraction(const Cloud& c, const std::vector<Vec3>& normals) {
  std::size_t out = 0;
  for (std::size_t i = 0; i < c.size(); ++i) out += normals[i].dot(c.point(i)) > 0;
  return static_cast<double>(out) / static_cast<double>(c.size());
}

}  // namespace

TEST_CASE("normals: PCA of a plane's points is its normal, fewer than 3 points give zero") {
  const Cloud plane = test::grid_plane(6);
  std::vector<std::uint32_t> all(plane.size());
  for (std::uint32_t i = 0; i < all.size(); ++i) all[i] = i;
  const Vec3 n = pca_normal(plane.view(), all);
  CHECK(std::abs(n.z()) == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(n.z() > 0);  // the largest component is made positive
  CHECK(pca_normal(plane.view(), std::span(all).first(2)).norm() == 0.0);
}

TEST_CASE("normals: the projection method is the direction of p* - p from the direct evaluation") {
  const Cloud c = noisy_sphere(3000, 1.0, 0.01, 21);
  const auto prm = defaults_for(c);
  NormalOptions o;
  o.method = NormalMethod::projection;
  o.orient = Orientation::none;
  NormalStats stats;
  const auto normals = estimate_normals(c.view(), prm, o, RunOptions{}, nullptr, &stats);
  DirectScratch scratch;
  for (std::size_t i = 0; i < c.size(); i += 97) {
    const Projection p = project_lsp_direct(c.view(), c.point(i), prm, scratch);
    const Vec3 m = p.point - c.point(i);
    if (m.norm() == 0) continue;
    CHECK((normals[i] - m.normalized()).norm() < 1e-9);
  }
  CHECK(stats.from_projection + stats.from_pca == c.size());
  CHECK(stats.from_projection > c.size() / 2);
}

TEST_CASE("normals: working-set PCA with MST orientation on a noisy sphere is accurate and outward") {
  const Cloud c = noisy_sphere(8000, 1.0, 0.003, 22);
  NormalOptions o;
  o.method = NormalMethod::pca;
  NormalStats stats;
  const auto normals = estimate_normals(c.view(), defaults_for(c), o, RunOptions{}, nullptr, &stats);
  double angle = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i)
    angle += std::acos(std::min(1.0, std::abs(normals[i].dot(c.point(i).normalized()))));
  angle = angle / static_cast<double>(c.size()) * 180.0 / M_PI;
  MESSAGE("mean angle error " << angle << " deg, " << stats.flipped << " flipped");
  CHECK(angle < 3.0);
  CHECK(outward_fraction(c, normals) == 1.0);
  CHECK(stats.components == 1);
  CHECK(stats.from_pca == c.size());
}

TEST_CASE(
    "normals: MST orientation turns every normal of a torus the same way, separate parts each get a seed") {
  Random rng(5);
  Cloud torus, truth_dir;
  std::vector<Vec3> truth;
  for (int i = 0; i < 6000; ++i) {
    const double t = rng.uniform(0, 2 * M_PI), f = rng.uniform(0, 2 * M_PI);
    const Vec3 n(std::cos(f) * std::cos(t), std::cos(f) * std::sin(t), std::sin(f));
    const Vec3 p = Vec3(std::cos(t), std::sin(t), 0.0) + 0.4 * n;
    torus.push_point(p.x(), p.y(), p.z());
    truth.push_back(n);
  }
  const Neighbours g = nearest_neighbours(torus.view(), 10, RunOptions{});
  auto normals = pca_normals(torus.view(), g, RunOptions{});
  NormalStats stats;
  orient_mst(torus.view(), g, normals, &stats);
  std::size_t agree = 0;
  for (std::size_t i = 0; i < normals.size(); ++i) agree += normals[i].dot(truth[i]) > 0;
  CHECK(agree == normals.size());  // outwards, like the truth: the top point is turned to +z
  CHECK(stats.components == 1);

  Cloud two = noisy_sphere(2000, 1.0, 0.0, 1);
  Cloud other = noisy_sphere(2000, 1.0, 0.0, 2);
  for (auto& x : other.x) x += 10.0;
  two.append(other);
  const Neighbours g2 = nearest_neighbours(two.view(), 8, RunOptions{});
  auto n2 = pca_normals(two.view(), g2, RunOptions{});
  NormalStats s2;
  orient_mst(two.view(), g2, n2, &s2);
  CHECK(s2.components == 2);
  std::size_t out = 0;
  for (std::size_t i = 0; i < two.size(); ++i)
    out += n2[i].dot(two.point(i) - Vec3(i < 2000 ? 0.0 : 10.0, 0, 0)) > 0;
  CHECK(out == two.size());
}

TEST_CASE("normals: the same normals for any thread count and block size") {
  const Cloud c = noisy_wave(5000, 0.1, 0.003, 23);
  const auto prm = defaults_for(c);
  for (const NormalMethod m : {NormalMethod::projection, NormalMethod::pca}) {
    NormalOptions o;
    o.method = m;
    RunOptions one, two;
    one.threads = 1;
    two.threads = 2;
    two.block_size = 7;
    const auto a = estimate_normals(c.view(), prm, o, one), b = estimate_normals(c.view(), prm, o, two);
    bool same = true;
    for (std::size_t i = 0; i < a.size(); ++i) same = same && a[i] == b[i];
    CHECK(same);
  }
}

TEST_CASE("normals: the neighbour graph excludes the point itself, also among duplicates") {
  Cloud c = test::grid_plane(5);
  for (int d = 0; d < 3; ++d) c.push_point(0, 0, 0);
  const Neighbours g = nearest_neighbours(c.view(), 4, RunOptions{});
  for (std::size_t i = 0; i < c.size(); ++i)
    for (auto j : g.of(i)) CHECK(j != i);
  const Cloud tiny = test::grid_plane(1);
  CHECK(nearest_neighbours(tiny.view(), 4, RunOptions{}).k == 0);
}
