#include "ops/surface/boundary.hpp"

#include "ops/curve.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

namespace lsproj {

namespace {

constexpr double kCornerTurn = 30.0 * 3.14159265358979323846 / 180.0;

std::invalid_argument boundary_error(const std::string& what) {
  return std::invalid_argument("the boundary " + what);
}

// Squared distance between the segments [p1, q1] and [p2, q2] (Ericson, Real-Time Collision
// Detection, 5.1.9).
double segment_distance2(const Vec3& p1, const Vec3& q1, const Vec3& p2, const Vec3& q2) {
  const Vec3 d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0, t = 0;
  if (a <= 0 && e <= 0) return r.squaredNorm();
  if (a <= 0) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= 0) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), den = a * e - b * b;
      s = den > 0 ? std::clamp((b * f - c * e) / den, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return (p1 + s * d1 - (p2 + t * d2)).squaredNorm();
}

std::vector<double> segment_lengths(const std::vector<Vec3>& closed) {
  std::vector<double> len(closed.size());
  for (std::size_t i = 0; i < closed.size(); ++i)
    len[i] = (closed[(i + 1) % closed.size()] - closed[i]).norm();
  return len;
}

void check_simple(const std::vector<Vec3>& closed, const std::vector<double>& len) {
  std::vector<double> sorted = len;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2),
                   sorted.end());
  const double tol = 0.05 * sorted[sorted.size() / 2];
  const std::size_t n = closed.size();
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 2; j < n; ++j) {
      if (i == 0 && j == n - 1) continue;  // adjacent across the closing point
      if (segment_distance2(closed[i], closed[(i + 1) % n], closed[j], closed[(j + 1) % n]) <= tol * tol)
        throw boundary_error("intersects itself: its segments " + std::to_string(i) + " and " +
                             std::to_string(j) + " cross (points " + std::to_string(i) + " and " +
                             std::to_string(j) + " onwards)");
    }
}

// The point at arc length s (any real: taken modulo the perimeter) along the closed polyline.
Vec3 point_at(const std::vector<Vec3>& closed, const std::vector<double>& start, double perimeter, double s) {
  s = std::fmod(s, perimeter);
  if (s < 0) s += perimeter;
  const std::size_t i =
      static_cast<std::size_t>(std::upper_bound(start.begin(), start.end(), s) - start.begin()) - 1;
  const Vec3& a = closed[i];
  const Vec3& b = closed[(i + 1) % closed.size()];
  const double len = (i + 1 < start.size() ? start[i + 1] : perimeter) - start[i];
  return len > 0 ? Vec3(a + (s - start[i]) / len * (b - a)) : a;
}

std::vector<double> arc_starts(const std::vector<double>& len) {
  std::vector<double> start(len.size(), 0.0);
  for (std::size_t i = 1; i < len.size(); ++i) start[i] = start[i - 1] + len[i - 1];
  return start;
}

// The polyline from corner a to corner b (cyclic), both included.
std::vector<Vec3> section(const std::vector<Vec3>& closed, std::size_t a, std::size_t b) {
  std::vector<Vec3> out;
  for (std::size_t i = a;; i = (i + 1) % closed.size()) {
    out.push_back(closed[i]);
    if (i == b) break;
  }
  return out;
}

double polyline_length(const std::vector<Vec3>& p) {
  double s = 0;
  for (std::size_t i = 1; i < p.size(); ++i) s += (p[i] - p[i - 1]).norm();
  return s;
}

BSplineCurve side_curve(std::vector<Vec3> points, bool reverse) {
  if (reverse) std::reverse(points.begin(), points.end());
  const std::size_t samples = std::clamp<std::size_t>(2 * points.size(), 16, 400);
  return interpolate_bspline(sample_polyline(points, samples));
}

Vec3 side_at(const BSplineCurve& c, double t) {
  return c.at(c.first() + t * (c.last() - c.first()));
}

}  // namespace

std::array<std::size_t, 4> sharpest_corners(const std::vector<Vec3>& closed) {
  const auto len = segment_lengths(closed);
  const auto start = arc_starts(len);
  const double perimeter = std::accumulate(len.begin(), len.end(), 0.0);
  const double w = perimeter / 50;
  std::vector<double> turn(closed.size());
  for (std::size_t i = 0; i < closed.size(); ++i) {
    const Vec3 in = closed[i] - point_at(closed, start, perimeter, start[i] - w);
    const Vec3 out = point_at(closed, start, perimeter, start[i] + w) - closed[i];
    const double c = in.norm() > 0 && out.norm() > 0 ? in.normalized().dot(out.normalized()) : 1.0;
    turn[i] = std::acos(std::clamp(c, -1.0, 1.0));
  }
  std::vector<std::size_t> order(closed.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return turn[a] > turn[b]; });
  std::vector<std::size_t> picked;
  for (const std::size_t i : order) {
    const bool apart = std::all_of(picked.begin(), picked.end(), [&](std::size_t j) {
      const double d = std::abs(start[i] - start[j]);
      return std::min(d, perimeter - d) >= 2 * w;
    });
    if (turn[i] < kCornerTurn) break;
    if (apart) picked.push_back(i);
    if (picked.size() == 4) break;
  }
  if (picked.size() < 4)
    throw boundary_error(
        "has " + std::to_string(picked.size()) +
        " corners (turns of 30 degrees or more, a 25th of its perimeter apart): a patch needs 4; "
        "give them by index (--corners)");
  std::sort(picked.begin(), picked.end());
  return {picked[0], picked[1], picked[2], picked[3]};
}

PatchBoundary patch_boundary(const std::vector<Vec3>& given, const std::vector<std::size_t>& corners) {
  for (std::size_t i = 0; i < given.size(); ++i)
    if (!given[i].allFinite()) throw boundary_error("point " + std::to_string(i) + " is not finite");
  // Consecutive repeats dropped (they make no segment); index_of maps a given index to the kept one.
  std::vector<Vec3> closed;
  std::vector<std::size_t> index_of(given.size());
  for (std::size_t i = 0; i < given.size(); ++i) {
    if (closed.empty() || given[i] != closed.back()) closed.push_back(given[i]);
    index_of[i] = closed.size() - 1;
  }
  if (closed.size() >= 2 && closed.back() == closed.front()) {  // a repeated closing point
    closed.pop_back();
    for (auto& k : index_of) k %= closed.size();
  }
  if (closed.size() < 4)
    throw boundary_error("needs at least 4 distinct points, found " + std::to_string(closed.size()));
  const auto len = segment_lengths(closed);
  const double longest_other = *std::max_element(len.begin(), len.end() - 1);
  if (len.back() > 5 * longest_other)
    throw boundary_error("is open: its last point is " + std::to_string(len.back()) +
                         " from its first, more than 5 times its longest segment (" +
                         std::to_string(longest_other) + "); repeat the first point at the end to close it");
  check_simple(closed, len);

  PatchBoundary b;
  b.polyline = closed;
  if (!corners.empty()) {
    if (corners.size() != 4)
      throw boundary_error("needs 4 corners, " + std::to_string(corners.size()) + " given");
    std::array<std::size_t, 4> k{};
    for (std::size_t c = 0; c < 4; ++c) {
      if (corners[c] >= given.size())
        throw boundary_error("has " + std::to_string(given.size()) + " points: corner index " +
                             std::to_string(corners[c]) + " is out of range");
      k[c] = index_of[corners[c]];
    }
    const std::size_t n = closed.size();
    for (std::size_t c = 1; c < 4; ++c) {
      const std::size_t prev = (k[c - 1] + n - k[0]) % n, here = (k[c] + n - k[0]) % n;
      if (here == 0 || here <= prev)
        throw boundary_error("corners must be 4 distinct points in the boundary's order (corner " +
                             std::to_string(c) + " is not after corner " + std::to_string(c - 1) + ")");
    }
    b.corners = k;
  } else {
    b.corners = sharpest_corners(closed);
  }
  const auto& k = b.corners;
  const auto bottom = section(closed, k[0], k[1]), right = section(closed, k[1], k[2]),
             top = section(closed, k[2], k[3]), left = section(closed, k[3], k[0]);
  b.sides = {side_curve(bottom, false), side_curve(right, false), side_curve(top, true),
             side_curve(left, true)};
  b.lengths = {polyline_length(bottom), polyline_length(right), polyline_length(top), polyline_length(left)};
  return b;
}

Vec3 coons_point(const PatchBoundary& b, double u, double v) {
  const auto f0 = [](double t) { return 1 - t; };
  const auto f1 = [](double t) { return t; };
  const Vec3 c0 = side_at(b.sides[0], u), c1 = side_at(b.sides[2], u);
  const Vec3 d0 = side_at(b.sides[3], v), d1 = side_at(b.sides[1], v);
  const Vec3 p00 = side_at(b.sides[0], 0), p10 = side_at(b.sides[0], 1), p01 = side_at(b.sides[2], 0),
             p11 = side_at(b.sides[2], 1);
  return f0(v) * c0 + f1(v) * c1 + f0(u) * d0 + f1(u) * d1 -
         (f0(u) * f0(v) * p00 + f1(u) * f0(v) * p10 + f0(u) * f1(v) * p01 + f1(u) * f1(v) * p11);
}

}  // namespace lsproj
