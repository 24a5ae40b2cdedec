// One call per operation, with the library's defaults resolved inside (h, min-support and the fit
// from the cloud: docs/parameters.md): project, thin, normals, curve, contour and register. Each
// builds the cloud's spatial index unless one is passed, so that several calls can share it.
#pragma once

#include <lsproj/bspline.hpp>
#include <lsproj/cloud.hpp>
#include <lsproj/params.hpp>
#include <lsproj/projection.hpp>

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace lsproj {

class SpatialIndex;

// The calls read a cloud's points through a CloudView: a Cloud converts to one, and
// CloudView::interleaved reads x y z triples (an (N, 3) array) where they lie, without a copy.

// The spatial index of a cloud (a copy of its points in a k-d tree with the moments the fast path
// bounds): built once, reused by every call on that cloud.
class Index {
 public:
  Index() = default;
  explicit Index(const CloudView& cloud, const RunOptions& run = {});
  bool empty() const { return !impl_; }
  const SpatialIndex* get() const { return impl_.get(); }

 private:
  std::shared_ptr<const SpatialIndex> impl_;
};

// What a call resolved and what its projections did.
struct Report {
  ResolvedParams params;
  RunStats stats;
};

// Resolves the automatic parameters against a cloud (its spacing and noise: docs/fit.md).
ResolvedParams resolve(const Params& params, const CloudView& cloud, const RunOptions& run = {},
                       const Index* index = nullptr);

// Projects every query onto the cloud (PointLSP, spec §4); results in query order.
std::vector<Projection> project(const CloudView& cloud, const CloudView& queries, const Params& params = {},
                                const RunOptions& run = {}, const Index* index = nullptr,
                                Report* report = nullptr);
// Directed projection of every query along `direction` (spec §2; any non-zero vector).
std::vector<Projection> project_along(const CloudView& cloud, const CloudView& queries, const Vec3& direction,
                                      const Params& params = {}, const RunOptions& run = {},
                                      const Index* index = nullptr, Report* report = nullptr);

// Thinning (spec §5.1): every point moves to its projection onto the unmodified cloud.
Report thin(Cloud& cloud, const Params& params = {}, const RunOptions& run = {},
            const Index* index = nullptr);
// The same, the cloud read where it lies and its moved points written to `moved` (resized to the
// cloud's size, coordinates only): the same bits as thinning a copy in place.
Report thin(const CloudView& cloud, Cloud& moved, const Params& params = {}, const RunOptions& run = {},
            const Index* index = nullptr);

// Oriented normals (spec §5.2).
enum class NormalMethod {
  fit,         // the normal of the surface fitted to the final working set (Params::fit), at p*;
               // PCA of the working set where the fit kept the mean
  projection,  // the paper's: the self-projection's direction; PCA of the final working set where p* = p
  pca,         // PCA of the final working set for every point
};
enum class Orientation { none, mst };

struct NormalOptions {
  // The fitted surface's normal by default (docs/fit.md: perf/normals). The paper's projection
  // direction is 47-87 degrees off on noisy shapes (p* - p is dominated by the tangential offset of
  // the working set's mean).
  NormalMethod method = NormalMethod::fit;
  Orientation orient = Orientation::mst;
  std::size_t neighbours = 10;  // k of the neighbourhood graph; also the fewest points a PCA uses
};

struct NormalStats {
  std::size_t from_fit = 0;         // normals of the fitted surface
  std::size_t from_projection = 0;  // normals taken from p* - p
  std::size_t from_pca = 0;         // normals from a PCA (p* = p, or the pca method)
  std::size_t flipped = 0;          // normals the orientation turned round
  std::size_t components = 0;       // connected parts of the neighbourhood graph (one seed each)
};

std::vector<Vec3> normals(const CloudView& cloud, const Params& params = {},
                          const NormalOptions& options = {}, const RunOptions& run = {},
                          const Index* index = nullptr, NormalStats* stats = nullptr);

// A curve onto a cloud (spec §5.3): sampled, LSP-projected, smoothed, interpolated by a B-spline.
struct CurveOptions {
  std::size_t samples = 200;  // points along the curve
  double smoothing = 1.0;     // lambda of the second-difference fairing of the projected points
};
struct CurveResult {
  std::vector<Vec3> samples, projected, smoothed;
  BSplineCurve curve;  // interpolating `smoothed`
};
// The curve given as a polyline (at least two distinct points) or as a B-spline.
CurveResult curve_onto(const CloudView& cloud, const std::vector<Vec3>& polyline, const Params& params = {},
                       const CurveOptions& options = {}, const RunOptions& run = {},
                       const Index* index = nullptr);
CurveResult curve_onto(const CloudView& cloud, const BSplineCurve& curve, const Params& params = {},
                       const CurveOptions& options = {}, const RunOptions& run = {},
                       const Index* index = nullptr);

// The contour of a 2-D cloud (spec §5.4; an image's thresholded pixels): a closed curve started as
// a circle, projected, smoothed and re-spaced round after round until it settles.
struct ContourOptions {
  std::size_t samples = 128;  // points along the curve
  double smoothing = 1.0;     // lambda of smooth_polyline, each round
  double tolerance = 0.01;    // stop when no point moved farther than this from the previous curve
  int max_rounds = 200;
};

struct ContourResult {
  std::vector<Vec3> start, points;  // the initial curve and the final one, as closed polylines
  BSplineCurve curve;               // closed cubic through `points`
  int rounds = 0;
  bool converged = false;
  std::vector<double> changes;  // per round: the farthest a point moved from the previous curve
};

// `start` is the initial closed polyline (circle_points makes a circle).
ContourResult contour(const CloudView& cloud, const std::vector<Vec3>& start, const Params& params = {},
                      const ContourOptions& options = {}, const RunOptions& run = {},
                      const Index* index = nullptr);
// n points of the circle about centre (in the z = centre.z plane), counter-clockwise from +x.
std::vector<Vec3> circle_points(const Vec3& centre, double radius, std::size_t n);

// A scan region fitted with a B-spline surface for CAD (docs/surface.md): a dynamic base surface (DBS)
// that starts as the Coons patch of the boundary and follows the cloud by LSP projection
// parameterizes the points inside the boundary; a least-squares B-spline surface with thin-plate
// fairing is fitted to them, with parameter correction.
struct SurfaceOptions {
  // Indices into the boundary polyline of its four corners, in its order; empty: the four vertices
  // of sharpest turn (each at least 30 degrees).
  std::vector<std::size_t> corners;
  int degree = 3;                            // in u and in v, 1..7
  std::size_t control_u = 0, control_v = 0;  // control points per direction; 0: chosen by generalized
                                             // cross-validation over nets of 4 to 128 spans
  double smoothing = 1e-4;                   // lambda of the thin-plate fairing (relative: docs/surface.md)
  double max_distance = 0;                   // points farther from the DBS are dropped; 0: 3 h
  int corrections = 3;                       // parameter corrections of the final fit
  int base_iterations = 50;                  // the most DBS rounds
  double base_tolerance = 0;                 // stop once no DBS grid point moves farther; 0: h / 100
};

struct SurfaceFitReport {
  double rms = 0, max = 0;  // cloud-to-surface distances of the points used
  std::size_t points_used = 0, points_outside = 0, points_far = 0;
  int iterations = 0;      // DBS rounds
  bool converged = false;  // the DBS settled within base_tolerance
  int corrections = 0;     // parameter corrections of the final surface
  std::size_t fold_overs = 0;
  std::vector<double> base_moves;  // per DBS round: the farthest a grid point moved
  // The nets tried by the cross-validation: control points per direction, the RMS residual at the
  // DBS parameters, the GCV score and the net's fold-overs.
  struct Trial {
    std::size_t control_u, control_v;
    double rms, gcv;
    std::size_t fold_overs;
  };
  std::vector<Trial> trials;
  // Seconds of each phase: "base" (the DBS rounds), "parameterize", "select" (the cross-validation),
  // "fit" (the final fit and its corrections).
  std::vector<std::pair<std::string, double>> seconds;
};

struct SurfaceResult {
  BSplineSurface surface;  // the fitted surface
  BSplineSurface base;     // the final DBS
  std::array<std::size_t, 4> corners{};
  // The points used: their indices in the cloud, (u, v) and signed distances to the surface.
  std::vector<std::size_t> used;
  std::vector<double> u, v, distance;
  SurfaceFitReport report;
};

// Throws std::invalid_argument saying what is wrong with the boundary (open, self-intersecting,
// corners) or the region (far from the cloud, too few points inside).
SurfaceResult fit_surface(const CloudView& cloud, const std::vector<Vec3>& boundary,
                          const Params& params = {}, const SurfaceOptions& options = {},
                          const RunOptions& run = {}, const Index* index = nullptr);

// Rigid registration by ICP with LSP pairs (spec §5.5).
enum class Correspondence { lsp, closest_point };

struct IcpOptions {
  Correspondence pairing = Correspondence::lsp;
  int max_iters = 60;
  double tolerance = 1e-9;  // stop once the RMS improves by less than this fraction of itself
  Eigen::Matrix4d initial = Eigen::Matrix4d::Identity();
};

struct IcpResult {
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // maps source coordinates onto the target
  double rms = 0.0;                                         // of the final pairs, after the transform
  int iterations = 0;
  bool converged = false;           // false: stopped by max_iters
  std::vector<double> rms_history;  // per iteration, before its update
};

// The transform taking `source` onto `target`; `target_index` indexes the target.
IcpResult register_clouds(const CloudView& source, const CloudView& target, const Params& params = {},
                          const IcpOptions& options = {}, const RunOptions& run = {},
                          const Index* target_index = nullptr);

}  // namespace lsproj
