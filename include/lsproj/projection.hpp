// The result of projecting one query: p*, its direction, t, the passes it took, the support, why it
// stopped and the surface it was projected onto.
#pragma once

#include <lsproj/cloud.hpp>

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace lsproj {

enum class StopReason : std::uint8_t { converged = 0, max_iters = 1, min_support = 2 };
const char* name_of(StopReason r);

// The surface the returned point lies on: what the quadric fit fell back to where its system is
// ill-conditioned (a plane for too few effective points or a ring of them, the mean for a
// collinear set or one point), or the quadric itself.
enum class FittedSurface : std::uint8_t { mean = 0, plane = 1, quadric = 2 };
const char* name_of(FittedSurface s);

struct Projection {
  Vec3 point = Vec3::Zero();      // p*
  Vec3 direction = Vec3::Zero();  // n: unit m / |m| for LSP (zero where m = 0); the unit DP direction
  double t = 0.0;                 // t* of the returned pass
  std::uint32_t iterations = 0;   // K of the returned pass
  std::uint64_t support = 0;      // |S| of the set p* was computed on
  StopReason stop = StopReason::converged;
  FittedSurface surface = FittedSurface::mean;  // what the point was projected onto (engine/fit.hpp)
  double residual = 0.0;  // the quadric's residual variance, an estimate of the noise's (0 otherwise)
};

// Counts over many projections: stop reasons, fitted surfaces, passes and supports.
struct RunStats {
  std::array<std::size_t, 3> stops{};     // count per StopReason
  std::array<std::size_t, 3> surfaces{};  // count per FittedSurface
  std::size_t iterations_total = 0;
  std::size_t support_total = 0;
  std::size_t count() const { return stops[0] + stops[1] + stops[2]; }
  void add(const Projection& r);
  void add(const RunStats& other);
};

RunStats summarize(const std::vector<Projection>& results);

}  // namespace lsproj
