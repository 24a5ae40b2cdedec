// Rigid registration by ICP (spec §5.5): each iteration pairs every source point with its LSP
// projection onto the target (or, as the classic baseline, its closest target point) and solves the
// rigid motion in closed form (Umeyama / Kabsch), until the RMS stops improving.
#pragma once

#include <lsproj/cloud.hpp>
#include <lsproj/operations.hpp>
#include "engine/index.hpp"
#include "engine/params.hpp"
#include "engine/scheduler.hpp"

#include <Eigen/Geometry>

#include <string>
#include <vector>

namespace lsproj {

// Registers source onto target. `target_index` (LSP pairing) is built when null.
IcpResult register_icp(const CloudView& source, const CloudView& target, const EngineParams& params,
                       const IcpOptions& options, const RunOptions& run,
                       const SpatialIndex* target_index = nullptr);

// Angle (radians) of the rotation that takes a's rotation to b's, and the distance of their translations.
double rotation_angle_between(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b);
double translation_between(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b);

}  // namespace lsproj
