// An experiment, not a peer: an algebraic-sphere MLS projection (Guennebaud and Gross 2007, the
// fit with normal constraints in closed form) over nanoflann, to tell what of APSS's accuracy comes
// from the sphere, the re-centring and the normals' orientation. Normals: PCA of the 30 nearest
// points, oriented within each neighbourhood by the normal of its point nearest to the current
// position, or (`orient`) by the true normals. Weights (1 - d^2/h^2)^4 within h, re-centred on each
// new position until it moves by less than 1e-4 h, at most `steps` times.
#pragma once

#include "engine/kdtree.hpp"
#include "ops/normals.hpp"
#include "peer_smoothing.hpp"

#include <tbb/parallel_for.h>

#include <chrono>
#include <cmath>
#include <vector>

namespace lsproj::perf {

inline Smoothed sphere_probe_smooth(const Cloud& cloud, double h, int steps,
                                    const std::vector<Vec3>* orient = nullptr) {
  const auto t0 = std::chrono::steady_clock::now();
  const CloudTree t(cloud.view());
  // PCA of each point and its 29 nearest (ops/normals.hpp), unoriented.
  std::vector<Vec3> normals =
      pca_normals(cloud.view(), nearest_neighbours(cloud.view(), 29, RunOptions{}), RunOptions{});
  if (orient)
    for (std::size_t i = 0; i < normals.size(); ++i)
      if (normals[i].dot((*orient)[i]) < 0) normals[i] = -normals[i];
  Smoothed out;
  out.points.resize(cloud.size());
  tbb::parallel_for(std::size_t{0}, cloud.size(), [&](std::size_t i) {
    std::vector<std::pair<std::size_t, double>> found;
    Vec3 x = cloud.point(i);
    for (int step = 0; step < steps; ++step) {
      const double qx[3] = {x.x(), x.y(), x.z()};
      found.clear();
      t.tree.radiusSearch(qx, h * h, found, nanoflann::SearchParams(32, 0, true));
      if (found.size() < 4) break;
      const Vec3 ref = normals[found.front().first];
      double sw = 0, mpn = 0, mpp = 0;
      Vec3 mp = Vec3::Zero(), mn = Vec3::Zero();
      for (const auto& f : found) {
        const double u = 1.0 - f.second / (h * h);
        const double w = u * u * u * u;
        const Vec3 p = (cloud.point(f.first) - x) / h;
        Vec3 n = normals[f.first];
        if (!orient && n.dot(ref) < 0) n = -n;
        sw += w;
        mp += w * p;
        mn += w * n;
        mpn += w * p.dot(n);
        mpp += w * p.squaredNorm();
      }
      mp /= sw;
      mn /= sw;
      mpn /= sw;
      mpp /= sw;
      const double u4 = 0.5 * (mpn - mp.dot(mn)) / (mpp - mp.squaredNorm());
      const Vec3 u = mn - 2.0 * u4 * mp;
      const double u0 = -u.dot(mp) - u4 * mpp;
      Vec3 y;
      if (std::abs(u4) < 1e-9 * u.norm()) {
        y = -(u0 / u.squaredNorm()) * u;
      } else {
        const Vec3 c = -u / (2.0 * u4);
        const double r2 = c.squaredNorm() - u0 / u4;
        if (!(r2 > 0)) break;
        const double cn = c.norm();
        y = cn > 0 ? Vec3(c * (1.0 - std::sqrt(r2) / cn)) : Vec3::Zero();
      }
      x += h * y;
      if (y.norm() < 1e-4) break;
    }
    out.points[i] = x;
  });
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace lsproj::perf
