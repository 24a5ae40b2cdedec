// Scans of real shapes for the benchmarks: an OFF mesh (Debian's libcgal-demo data, fetched by
// scripts/cgal-meshes.sh) sampled uniformly by area with Gaussian noise along the true normal.
#pragma once

#include <lsproj/cloud.hpp>

#include <array>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace lsproj::perf {

struct Mesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;  // polygons fanned into triangles
  double area() const {
    double a = 0;
    for (const auto& t : triangles) a += triangle_area(t);
    return a;
  }
  double triangle_area(const std::array<std::uint32_t, 3>& t) const {
    return 0.5 * (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]).norm();
  }
  double diagonal() const {
    Vec3 lo = vertices.front(), hi = vertices.front();
    for (const auto& v : vertices) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    return (hi - lo).norm();
  }
};

// Reads an OFF file, coloured (COFF) or with normals (NOFF) too: whatever follows a vertex's x y z
// or a face's indices on its line is skipped. The benchmark's own input: trusted, errors throw.
inline Mesh read_off(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::string word;
  in >> word;
  if (word.size() < 3 || word.compare(word.size() - 3, 3, "OFF") != 0)
    throw std::runtime_error(path + ": not an OFF file");
  std::size_t nv = 0, nf = 0, ne = 0;
  in >> nv >> nf >> ne;
  std::string rest;
  std::getline(in, rest);
  Mesh m;
  m.vertices.resize(nv);
  for (auto& v : m.vertices) {
    in >> v.x() >> v.y() >> v.z();
    std::getline(in, rest);
  }
  for (std::size_t f = 0; f < nf; ++f) {
    std::size_t k = 0;
    in >> k;
    std::vector<std::uint32_t> ids(k);
    for (auto& i : ids) in >> i;
    std::getline(in, rest);  // colours, if any
    for (std::size_t j = 1; j + 1 < k; ++j) m.triangles.push_back({ids[0], ids[j], ids[j + 1]});
  }
  if (!in) throw std::runtime_error(path + ": truncated");
  return m;
}

// Mean spacing of n points on the mesh: sqrt(area / n), the unit the noise is given in.
inline double mean_spacing(const Mesh& m, std::size_t n) {
  return std::sqrt(m.area() / static_cast<double>(n));
}

// n points uniform by area, each moved by N(0, sigma) along its triangle's normal. With moved = false
// the same points stay on the mesh (the same draws, the noise not applied).
// Where `normals` is given, it receives each point's true normal (its triangle's).
inline Cloud sample_mesh(const Mesh& m, std::size_t n, double sigma, std::uint64_t seed, bool moved = true,
                         std::vector<Vec3>* normals = nullptr) {
  if (normals) normals->clear();
  std::vector<double> cumulative(m.triangles.size());
  double total = 0;
  for (std::size_t i = 0; i < m.triangles.size(); ++i)
    cumulative[i] = total += m.triangle_area(m.triangles[i]);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, sigma);
  Cloud c;
  c.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double pick = u(rng) * total;
    std::size_t t = static_cast<std::size_t>(std::lower_bound(cumulative.begin(), cumulative.end(), pick) -
                                             cumulative.begin());
    if (t >= m.triangles.size()) t = m.triangles.size() - 1;
    const auto& tri = m.triangles[t];
    double a = u(rng), b = u(rng);
    if (a + b > 1) {
      a = 1 - a;
      b = 1 - b;
    }
    const Vec3 &p0 = m.vertices[tri[0]], &p1 = m.vertices[tri[1]], &p2 = m.vertices[tri[2]];
    Vec3 normal = (p1 - p0).cross(p2 - p0);
    const double len = normal.norm();
    normal = len > 0 ? Vec3(normal / len) : Vec3::Zero();
    const double along = noise(rng);
    const Vec3 p = p0 + a * (p1 - p0) + b * (p2 - p0) + (moved ? along : 0.0) * normal;
    c.push_point(p.x(), p.y(), p.z());
    if (normals) normals->push_back(normal);
  }
  return c;
}

}  // namespace lsproj::perf
