#include "ops/register.hpp"

#include "engine/kdtree.hpp"

#include <Eigen/SVD>

#include <cmath>
#include <optional>

namespace lsproj {

namespace {

Cloud transformed(const CloudView& c, const Eigen::Matrix4d& T) {
  Cloud out;
  out.resize(c.size());
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const Vec3 t = T.topRightCorner<3, 1>();
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Vec3 p = R * c.point(i) + t;
    out.x[i] = p.x();
    out.y[i] = p.y();
    out.z[i] = p.z();
  }
  return out;
}

}  // namespace

IcpResult register_icp(const CloudView& source, const CloudView& target, const EngineParams& params,
                       const IcpOptions& options, const RunOptions& run, const SpatialIndex* target_index) {
  IcpResult r;
  r.transform = options.initial;
  std::optional<SpatialIndex> own;
  std::optional<CloudTree> nearest;
  if (options.pairing == Correspondence::lsp && !target_index)
    target_index = &own.emplace(build_index(target, run));
  if (options.pairing == Correspondence::closest_point) nearest.emplace(target);
  Eigen::Matrix3Xd from(3, source.size()), to(3, source.size());
  double previous = std::numeric_limits<double>::infinity();
  for (r.iterations = 1;; ++r.iterations) {
    const Cloud moved = transformed(source, r.transform);
    if (options.pairing == Correspondence::lsp) {
      const auto pr = project_queries(target, moved.view(), params, std::nullopt, run, target_index);
      for (std::size_t i = 0; i < pr.size(); ++i) to.col(static_cast<Eigen::Index>(i)) = pr[i].point;
    } else {
      for_each_block(moved.size(), run, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
          const double q[3] = {moved.x[i], moved.y[i], moved.z[i]};
          std::size_t idx;
          double d2;
          nearest->tree.knnSearch(q, 1, &idx, &d2);
          to.col(static_cast<Eigen::Index>(i)) = target.point(idx);
        }
      });
    }
    double sum = 0.0;
    for (std::size_t i = 0; i < moved.size(); ++i) {
      from.col(static_cast<Eigen::Index>(i)) = moved.point(i);
      sum += (moved.point(i) - to.col(static_cast<Eigen::Index>(i))).squaredNorm();
    }
    r.rms = std::sqrt(sum / static_cast<double>(moved.size()));
    r.rms_history.push_back(r.rms);
    if (previous - r.rms <= options.tolerance * r.rms) {  // also a worsening step, and an exact fit (rms 0)
      r.converged = true;
      break;
    }
    if (r.iterations >= options.max_iters) break;
    previous = r.rms;
    const Eigen::Matrix4d step = Eigen::umeyama(from, to, false);
    r.transform = step * r.transform;
  }
  return r;
}

double rotation_angle_between(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  const Eigen::Matrix3d d = a.topLeftCorner<3, 3>().transpose() * b.topLeftCorner<3, 3>();
  return std::acos(std::clamp((d.trace() - 1.0) / 2.0, -1.0, 1.0));
}

double translation_between(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  return (a.topRightCorner<3, 1>() - b.topRightCorner<3, 1>()).norm();
}

}  // namespace lsproj
