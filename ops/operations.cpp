// The public one-call operations (<lsproj/operations.hpp>): each resolves the parameters against
// the cloud and builds its index where none is given, then runs the operation of ops/.
#include <lsproj/operations.hpp>

#include "engine/auto_params.hpp"
#include "engine/index.hpp"
#include "engine/scheduler.hpp"
#include "ops/contour.hpp"
#include "ops/curve.hpp"
#include "ops/normals.hpp"
#include "ops/register.hpp"
#include "ops/surface/fit_surface.hpp"
#include "ops/thin.hpp"

#include <stdexcept>

namespace lsproj {

namespace {

void check_nonempty(const CloudView& cloud) {
  if (cloud.size() == 0) throw std::invalid_argument("the cloud has no points");
}

// What every call starts from: the cloud checked, its index (the one given, or one built for the
// call) and the parameters resolved against it.
struct CallSetup {
  CallSetup(const CloudView& cloud, const Params& user, const RunOptions& run, const Index* given)
      : index((check_nonempty(cloud), given && !given->empty() ? *given : Index(cloud, run))),
        params(resolve(user, cloud, *index.get(), run)) {}
  const SpatialIndex* spatial() const { return index.get(); }
  Index index;
  EngineParams params;
};

std::vector<Projection> project_with(const CloudView& cloud, const CloudView& queries,
                                     const std::optional<Vec3>& direction, const Params& params,
                                     const RunOptions& run, const Index* given, Report* report) {
  const CallSetup setup(cloud, params, run, given);
  auto results = project_queries(cloud, queries, setup.params, direction, run, setup.spatial());
  if (report) *report = {setup.params, summarize(results)};
  return results;
}

}  // namespace

Index::Index(const CloudView& cloud, const RunOptions& run)
    : impl_(std::make_shared<const SpatialIndex>(build_index(cloud, run))) {}

ResolvedParams resolve(const Params& params, const CloudView& cloud, const RunOptions& run,
                       const Index* given) {
  return CallSetup(cloud, params, run, given).params;
}

std::vector<Projection> project(const CloudView& cloud, const CloudView& queries, const Params& params,
                                const RunOptions& run, const Index* index, Report* report) {
  return project_with(cloud, queries, std::nullopt, params, run, index, report);
}

std::vector<Projection> project_along(const CloudView& cloud, const CloudView& queries, const Vec3& direction,
                                      const Params& params, const RunOptions& run, const Index* index,
                                      Report* report) {
  if (!(direction.norm() > 0)) throw std::invalid_argument("the direction must be non-zero");
  return project_with(cloud, queries, direction, params, run, index, report);
}

Report thin(Cloud& cloud, const Params& params, const RunOptions& run, const Index* given) {
  const CallSetup setup(cloud, params, run, given);
  return {setup.params, thin_in_place(cloud, setup.params, run, setup.spatial())};
}

Report thin(const CloudView& cloud, Cloud& moved, const Params& params, const RunOptions& run,
            const Index* given) {
  const CallSetup setup(cloud, params, run, given);
  Cloud out;  // (`moved` may be the cloud the view reads)
  const RunStats stats = thin_into(cloud, out, setup.params, run, setup.spatial());
  moved = std::move(out);
  return {setup.params, stats};
}

std::vector<Vec3> normals(const CloudView& cloud, const Params& params, const NormalOptions& options,
                          const RunOptions& run, const Index* given, NormalStats* stats) {
  const CallSetup setup(cloud, params, run, given);
  return estimate_normals(cloud, setup.params, options, run, setup.spatial(), stats);
}

CurveResult curve_onto(const CloudView& cloud, const std::vector<Vec3>& polyline, const Params& params,
                       const CurveOptions& options, const RunOptions& run, const Index* given) {
  if (!has_length(polyline)) throw std::invalid_argument("the polyline needs two distinct points");
  const CallSetup setup(cloud, params, run, given);
  return curve_through(cloud, sample_polyline(polyline, options.samples), setup.params, options.smoothing,
                       run, setup.spatial());
}

CurveResult curve_onto(const CloudView& cloud, const BSplineCurve& curve, const Params& params,
                       const CurveOptions& options, const RunOptions& run, const Index* given) {
  if (const std::string err = curve.check(); !err.empty()) throw std::invalid_argument(err);
  const CallSetup setup(cloud, params, run, given);
  return curve_through(cloud, sample_curve(curve, options.samples), setup.params, options.smoothing, run,
                       setup.spatial());
}

SurfaceResult fit_surface(const CloudView& cloud, const std::vector<Vec3>& boundary, const Params& params,
                          const SurfaceOptions& options, const RunOptions& run, const Index* given) {
  check_surface_options(options);
  const CallSetup setup(cloud, params, run, given);
  return fit_surface_on(cloud, boundary, setup.params, options, run, setup.spatial());
}

ContourResult contour(const CloudView& cloud, const std::vector<Vec3>& start, const Params& params,
                      const ContourOptions& options, const RunOptions& run, const Index* given) {
  const CallSetup setup(cloud, params, run, given);
  return fit_contour(cloud, start, setup.params, options, run, setup.spatial());
}

IcpResult register_clouds(const CloudView& source, const CloudView& target, const Params& params,
                          const IcpOptions& options, const RunOptions& run, const Index* target_index) {
  check_nonempty(source);
  const CallSetup setup(target, params, run, target_index);
  return register_icp(source, target, setup.params, options, run, setup.spatial());
}

}  // namespace lsproj
