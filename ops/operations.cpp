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
#include "ops/thin.hpp"

#include <stdexcept>

namespace lsproj {

namespace {

// The index a call uses: the one given, or one built for it.
struct IndexFor {
  IndexFor(const Cloud& cloud, const RunOptions& run, const Index* given)
      : index(given && !given->empty() ? *given : Index(cloud, run)) {}
  const SpatialIndex& operator*() const { return *index.get(); }
  Index index;
};

void check_nonempty(const Cloud& cloud) {
  if (cloud.empty()) throw std::invalid_argument("the cloud has no points");
}

std::vector<Projection> project_with(const Cloud& cloud, const Cloud& queries,
                                     const std::optional<Vec3>& direction, const Params& params,
                                     const RunOptions& run, const Index* given, Report* report) {
  check_nonempty(cloud);
  const IndexFor index(cloud, run, given);
  const ResolvedParams resolved = resolve(params, cloud.view(), *index, run);
  auto results = project_queries(cloud.view(), queries.view(), resolved, direction, run, &*index);
  if (report) *report = {resolved, summarize(results)};
  return results;
}

}  // namespace

Index::Index(const Cloud& cloud, const RunOptions& run)
    : impl_(std::make_shared<const SpatialIndex>(build_index(cloud.view(), run))) {}

ResolvedParams resolve(const Params& params, const Cloud& cloud, const RunOptions& run, const Index* given) {
  check_nonempty(cloud);
  const IndexFor index(cloud, run, given);
  return resolve(params, cloud.view(), *index, run);
}

std::vector<Projection> project(const Cloud& cloud, const Cloud& queries, const Params& params,
                                const RunOptions& run, const Index* index, Report* report) {
  return project_with(cloud, queries, std::nullopt, params, run, index, report);
}

std::vector<Projection> project_along(const Cloud& cloud, const Cloud& queries, const Vec3& direction,
                                      const Params& params, const RunOptions& run, const Index* index,
                                      Report* report) {
  if (!(direction.norm() > 0)) throw std::invalid_argument("the direction must be non-zero");
  return project_with(cloud, queries, direction, params, run, index, report);
}

Report thin(Cloud& cloud, const Params& params, const RunOptions& run, const Index* given) {
  check_nonempty(cloud);
  const IndexFor index(cloud, run, given);
  Report report;
  report.params = resolve(params, cloud.view(), *index, run);
  report.stats = thin_in_place(cloud, report.params, run, &*index);
  return report;
}

std::vector<Vec3> normals(const Cloud& cloud, const Params& params, const NormalOptions& options,
                          const RunOptions& run, const Index* given, NormalStats* stats) {
  check_nonempty(cloud);
  const IndexFor index(cloud, run, given);
  const ResolvedParams resolved = resolve(params, cloud.view(), *index, run);
  return estimate_normals(cloud.view(), resolved, options, run, &*index, stats);
}

CurveResult curve_onto(const Cloud& cloud, const std::vector<Vec3>& polyline, const Params& params,
                       const CurveOptions& options, const RunOptions& run, const Index* given) {
  bool moves = false;
  for (std::size_t i = 1; i < polyline.size() && !moves; ++i) moves = polyline[i] != polyline[0];
  if (!moves) throw std::invalid_argument("the polyline needs two distinct points");
  check_nonempty(cloud);
  const IndexFor index(cloud, run, given);
  const ResolvedParams resolved = resolve(params, cloud.view(), *index, run);
  return curve_through(cloud.view(), sample_polyline(polyline, options.samples), resolved, options.smoothing,
                       run, &*index);
}

CurveResult curve_onto(const Cloud& cloud, const BSplineCurve& curve, const Params& params,
                       const CurveOptions& options, const RunOptions& run, const Index* given) {
  if (const std::string err = curve.check(); !err.empty()) throw std::invalid_argument(err);
  check_nonempty(cloud);
  const IndexFor index(cloud, run, given);
  const ResolvedParams resolved = resolve(params, cloud.view(), *index, run);
  return curve_through(cloud.view(), sample_curve(curve, options.samples), resolved, options.smoothing, run,
                       &*index);
}

ContourResult contour(const Cloud& cloud, const std::vector<Vec3>& start, const Params& params,
                      const ContourOptions& options, const RunOptions& run, const Index* given) {
  check_nonempty(cloud);
  const IndexFor index(cloud, run, given);
  const ResolvedParams resolved = resolve(params, cloud.view(), *index, run);
  return fit_contour(cloud.view(), start, resolved, options, run, &*index);
}

IcpResult register_clouds(const Cloud& source, const Cloud& target, const Params& params,
                          const IcpOptions& options, const RunOptions& run, const Index* target_index) {
  check_nonempty(source);
  check_nonempty(target);
  const IndexFor index(target, run, target_index);
  const ResolvedParams resolved = resolve(params, target.view(), *index, run);
  return register_icp(source.view(), target.view(), resolved, options, run, &*index);
}

}  // namespace lsproj
