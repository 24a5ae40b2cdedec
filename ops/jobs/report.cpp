#include "ops/jobs/report.hpp"

#include "engine/memory.hpp"
#include "engine/out_of_core/temp_storage.hpp"
#include "kernels/weights.hpp"
#include "ops/jobs/context.hpp"

namespace lsproj {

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

JobRecord::JobRecord(const std::string& command, const std::string& path) {
  doc_["command"] = command;
  if (!path.empty()) file_.emplace(path);
}

void JobRecord::set_out_of_core(const OutOfCoreBuildStats& build, const OutOfCorePlan& plan,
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

void JobRecord::set_threads(const JobContext& job) {
  doc_["threads"] = job.threads();
  doc_["threads_from"] = job.threads_from();
}

void JobRecord::set_prepared(const JobContext& job, const EngineParams& params, std::size_t estimated_bytes) {
  set_threads(job);
  params_ = params;
  doc_["params"] = to_json(params);
  doc_["memory"] = {{"budget_bytes", job.memory_budget()}, {"estimated_bytes", estimated_bytes}};
}

void JobRecord::set_projection(const RunStats& s, double seconds, bool exact, const FastCounters& fast) {
  stats_ = s;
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

void JobRecord::finish(const StageTimer& timer) {
  doc_["seconds"] = timer.to_json();
  doc_["memory"]["peak_resident_bytes"] = peak_resident_bytes();
  if (!file_) return;
  file_->write(doc_.dump(2) + "\n");
  file_->commit();
}

JobReport JobRecord::result() const {
  JobReport r;
  r.params = params_;
  r.stats = stats_;
  r.points = doc_.contains("points") && doc_["points"].is_number() ? doc_["points"].get<std::size_t>() : 0;
  r.out_of_core = doc_.contains("out_of_core");
  r.json = doc_.dump(2);
  return r;
}

}  // namespace lsproj
