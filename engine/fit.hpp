// The surface fitted to a query's final working set S_K, and the query's projection onto it.
// `mean` is the paper's p* (spec §3); `quadric` fits a weighted least-squares height quadric in the
// set's weighted PCA frame and projects onto it (docs/fit.md). Both evaluations, direct and fast,
// end on the same S_K and call this one function on it.
#pragma once

#include <lsproj/cloud.hpp>
#include <lsproj/params.hpp>
#include <lsproj/projection.hpp>

#include "engine/point_normals.hpp"
#include "kernels/fit_sums.hpp"

#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

namespace lsproj {

// S_K as offsets from the query (p_i - q) with their weights alpha_i: the columns the fit's sums
// (kernels/fit_sums.hpp) read. Their order is part of the result's bits.
using FitSet = kernels::FitPoints;

struct SurfaceProjection {
  Vec3 point = Vec3::Zero();   // the projection of q onto the fitted surface
  Vec3 normal = Vec3::Zero();  // LSP: the surface's unit normal there, oriented from q towards it;
                               // DP: the given direction
  double t = 0.0;              // point = q + t * normal (t >= 0 for LSP)
  FittedSurface surface = FittedSurface::mean;
  double n_eff = 0.0;     // the set's effective size, (sum alpha)^2 / sum alpha^2
  double residual = 0.0;  // the quadric's residual variance (0 for the plane and the mean)
};

// The quadric fit of `set` and q's projection onto it: the closest point (Newton from q's foot in
// the frame) for LSP (direction null), the nearest intersection with the line q + t * direction for
// DP along the unit *direction. `mean_point` is the set's weighted mean (the pass's p*), returned
// with surface = mean where the set spans no plane. Degenerate sets never give NaN.
SurfaceProjection project_onto_quadric(const FitSet& set, const Vec3& q, const Vec3* direction,
                                       const Vec3& mean_point);
// The per-point choice of scale: the quadric fit of `set` with its weights (scale h), and, where its
// residual variance exceeds the cloud's (the surface is not a quadric over the set: an edge, a
// tight bend), the fit with the weights of h / sqrt(2), h / 2, ... on the same set, the largest one
// whose residuals the noise explains (docs/fit.md). Where the set is grown past a core, the fit of
// all of it is tried first, and the choice goes on among the core's fits where that one's residuals
// are not the noise's. A function of the set (and its points' normals) alone, like the fit.
struct FitScales {
  int count = 1;           // scales to choose from (1: the fit of the set's own weights)
  double h = 1.0;          // the scale of the fit's weights
  double reference = 0.0;  // the cloud's median residual variance at h
  bool reweigh = false;    // the top fit weighs the set at h too, not by the set's own weights
  // Where 0 < core < the set's size, the fit of the whole set is kept only where its residuals are
  // close to the reference's (a standard deviation); elsewhere the choice is made on the set's core
  // nearest points.
  std::size_t core = 0;
  // With a core and the normal weights: the whole set is fitted first only where the core's points
  // keep, on average, most of their weight under the normal weights (the surface is flat about q);
  // elsewhere the choice starts at the core (docs/fit.md, "A larger set where the normals agree").
  bool whole_where_flat = false;
  // The normal weights (none where `normals` is empty or the set has no positions): each point's
  // weight times exp(-((1 - |n_i . n_q|) / (1 - cos bandwidth))^2) (kernels::normal_factors),
  // n_i its normal, n_q the normal of the set's point nearest to q.
  PointNormals normals{};
  double bandwidth_degrees = 0.0;
};
SurfaceProjection project_per_point_scale(const FitSet& set, const Vec3& q, const Vec3* direction,
                                          const Vec3& mean_point, const FitScales& scales,
                                          std::vector<double>& weights);

}  // namespace lsproj
