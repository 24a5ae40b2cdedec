#include "cli/report.hpp"

#include "engine/memory.hpp"
#include "engine/scheduler.hpp"
#include "engine/temp_storage.hpp"
#include "kernels/weights.hpp"

#include <cstdio>
#include <cstdlib>

namespace lsproj::cli {

void StageTimer::add(const std::string& stage, double seconds) {
  for (auto& [name, s] : seconds_)
    if (name == stage) {
      s += seconds;
      return;
    }
  seconds_.emplace_back(stage, seconds);
}

double StageTimer::operator[](const std::string& stage) const {
  for (const auto& [name, s] : seconds_)
    if (name == stage) return s;
  return 0.0;
}

json StageTimer::to_json() const {
  json j = json::object();
  double total = 0.0;
  for (const auto& [name, s] : seconds_) {
    j[name] = s;
    total += s;
  }
  j["total"] = total;
  return j;
}

RunReport::RunReport(const std::string& command, const std::optional<std::string>& path) {
  doc_["command"] = command;
  if (path) file_.emplace(*path);
}

void RunReport::set_out_of_core(const OutOfCoreBuildStats& build, const OutOfCorePlan& plan,
                                const std::string& temp_dir, const FarReads& far) {
  const TempTraffic traffic = temp_traffic();
  doc_["out_of_core"] = {{"subtrees", build.subtrees},
                         {"subtree_points", plan.subtree_points},
                         {"streamed_levels", build.streamed_levels},
                         {"selection_passes", build.selection_passes},
                         {"emit_points", plan.emit_points},
                         {"temp_dir", temp_dir},
                         {"temp_bytes_written", traffic.written},
                         {"temp_bytes_read", traffic.read},
                         {"far_pages_read", far.pages},
                         {"page_faults_major", major_page_faults()}};
}

void RunReport::set_prepared(const Common& c, const Prepared& p) {
  doc_["threads"] = thread_count(c.run);
  doc_["threads_from"] = c.threads_from;
  const ResolvedParams& r = p.params;
  doc_["params"] = {{"h", r.h},
                    {"auto_scale", r.auto_scale},
                    {"spacing", r.spacing},
                    {"eps", r.eps},
                    {"max_iters", r.max_iters},
                    {"min_support", r.min_support},
                    {"fit", name_of(r.fit)},
                    {"noise", r.noise},
                    {"fit_scales", r.fit_scales},
                    {"fit_residual", r.fit_residual},
                    {"fit_h", r.fit_h},
                    {"fit_core", r.fit_core},
                    {"fit_whole_where_flat", r.fit_whole_where_flat},
                    {"normal_radius", r.normal_radius},
                    {"normal_bandwidth", r.normal_bandwidth}};
  doc_["memory"] = {{"budget_bytes", c.memory_budget}, {"estimated_bytes", p.estimated_bytes}};
}

void RunReport::set_projection(const RunStats& s, double seconds, bool exact, const FastCounters& fast) {
  const double n = static_cast<double>(s.count());
  const auto per_query = [n](double total) { return n > 0 ? total / n : 0.0; };
  doc_["projection"] = {
      {"queries", s.count()},
      {"queries_per_second", seconds > 0 ? n / seconds : 0.0},
      {"evaluation", exact ? "direct" : "fast"},
      {"fitted_surfaces", {{"quadric", s.surfaces[2]}, {"plane", s.surfaces[1]}, {"mean", s.surfaces[0]}}},
      {"kernels", kernels::kernel_isa()},
      {"fast_path",
       {{"certified_decisions", fast.certified_decisions},
        {"exact_pass_one", fast.tightened},
        {"exact_pass_one_reasons",
         {{"opened_completely", fast.tightened - fast.pass_one_returned},
          {"returned", fast.pass_one_returned}}},
        {"min_support_heaviest", fast.heaviest},
        {"fallbacks", fast.fallbacks},
        {"direct_by_cost", fast.direct_by_cost},
        {"mean_leaves_weighed", per_query(static_cast<double>(fast.leaves_weighed))},
        {"mean_nodes_bounded", per_query(static_cast<double>(fast.nodes_bounded))},
        {"mean_refinement_rounds", per_query(static_cast<double>(fast.refinement_rounds))}}},
      {"stop_reasons", {{"converged", s.stops[0]}, {"max_iters", s.stops[1]}, {"min_support", s.stops[2]}}},
      {"mean_iterations", per_query(static_cast<double>(s.iterations_total))},
      {"mean_support", per_query(static_cast<double>(s.support_total))}};
}

void RunReport::finish(const StageTimer& timer) {
  doc_["seconds"] = timer.to_json();
  doc_["memory"]["peak_resident_bytes"] = peak_resident_bytes();
  if (!file_) return;
  file_->write(doc_.dump(2) + "\n");
  file_->commit();
}

void print_summary(const Common& c, const json& r) {
  if (c.quiet) return;
  const auto& p = r["projection"];
  std::fprintf(
      stderr,
      "%s: %zu queries, h = %.6g, %.0f queries/s on %d threads, %s path, %zu fallbacks (converged %zu, "
      "max-iters %zu, min-support %zu)\n",
      r["command"].get<std::string>().c_str(), p["queries"].get<std::size_t>(),
      r["params"]["h"].get<double>(), p["queries_per_second"].get<double>(), r["threads"].get<int>(),
      p["evaluation"].get<std::string>().c_str(), p["fast_path"]["fallbacks"].get<std::size_t>(),
      p["stop_reasons"]["converged"].get<std::size_t>(), p["stop_reasons"]["max_iters"].get<std::size_t>(),
      p["stop_reasons"]["min_support"].get<std::size_t>());
}

}  // namespace lsproj::cli
