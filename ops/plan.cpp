#include "ops/plan.hpp"

#include "engine/fit.hpp"
#include "engine/out_of_core/temp_storage.hpp"
#include "ops/params_json.hpp"
#include "ops/thin_out_of_core.hpp"

#include <lsproj/errors.hpp>

#include <tbb/enumerable_thread_specific.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

namespace lsproj {

namespace fs = std::filesystem;

namespace {

constexpr const char* kFormat = "lsproj-plan 2";
constexpr const char* kQueriesFile = "queries.sorted";
constexpr std::size_t kSamplesPerSubtree = 256;

std::string in_dir(const std::string& dir, const std::string& name) {
  return (fs::path(dir) / name).string();
}

// Writes a file whole under a temporary name, then renames it into place.
void write_atomically(const std::string& path, const void* data, std::uint64_t bytes) {
  const std::string temp = path + ".partial-" + std::to_string(::getpid());
  write_whole_file(temp, data, bytes);
  std::error_code ec;
  fs::rename(temp, path, ec);
  if (ec) {
    fs::remove(temp);
    throw OutputError(path, "cannot rename into place: " + ec.message());
  }
}

void write_json(const std::string& path, const nlohmann::ordered_json& j) {
  const std::string text = j.dump(2) + "\n";
  write_atomically(path, text.data(), text.size());
}

nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, "", "missing");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, "", std::string("not valid JSON: ") + e.what());
  }
}

std::string new_plan_id() {
  std::random_device rd;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%08x%08x", rd(), rd());
  return buf;
}

// A file of the plan mapped read-only, which must hold `bytes` (`what`: the count it is sized by).
MappedBuffer map_plan_file(const Plan& plan, const char* name, std::uint64_t bytes, const char* what) {
  MappedBuffer m = MappedBuffer::read_only(in_dir(plan.dir, name));
  if (m.size() != bytes) throw InputError(in_dir(plan.dir, name), "", std::string("not the plan's ") + what);
  return m;
}

// The plan's sorted queries (a projection plan).
MappedBuffer map_sorted_queries(const Plan& plan) {
  return map_plan_file(plan, kQueriesFile, std::uint64_t{plan.queries} * sizeof(QueryRecord), "query count");
}

// The input's columns (input order) as the part runs map them.
CloudView input_columns(const std::vector<MappedBuffer>& cols, std::size_t n) {
  return {cols[0].as<const double>(n), cols[1].as<const double>(n), cols[2].as<const double>(n)};
}

}  // namespace

std::size_t Plan::result_bytes() const {
  return projects() ? sizeof(ProjectionRecord) : 3 * sizeof(double);
}

QueryBlocks point_blocks(const SpatialIndex& index, std::size_t subtree_points) {
  QueryBlocks b;
  b.subtrees = top_subtrees(index, subtree_points);
  for (const SubtreeRange& s : b.subtrees) b.first.push_back(s.begin);
  b.first.push_back(index.size());
  return b;
}

std::vector<PlanPart> balance_parts(const CloudView& cloud, const SpatialIndex& index,
                                    const QueryBlocks& blocks,
                                    const std::function<Vec3(std::uint64_t)>& query_at,
                                    const EngineParams& params, const std::optional<Vec3>& direction,
                                    const RunOptions& options, std::size_t parts,
                                    const std::function<void()>& release) {
  const std::vector<SubtreeRange>& subtrees = blocks.subtrees;
  std::vector<double> cost(subtrees.size(), 0.0);
  for (std::size_t s = 0; s < subtrees.size(); ++s) {
    const std::uint64_t first = blocks.first[s], n = blocks.first[s + 1] - first;
    if (n == 0) continue;
    const std::uint64_t stride = std::max<std::uint64_t>(1, n / kSamplesPerSubtree);
    Cloud sample;
    for (std::uint64_t k = 0; k < n; k += stride) {
      const Vec3 q = query_at(first + k);
      sample.push_point(q.x(), q.y(), q.z());
    }
    FastCounters fast;
    RunOptions run = options;
    run.progress = {};
    tbb::enumerable_thread_specific<double> support;
    // In pieces with the pages dropped in between: strided queries share no pages.
    for (std::size_t at = 0; at < sample.size(); at += 64) {
      const std::size_t m = std::min<std::size_t>(64, sample.size() - at);
      const CloudView piece{sample.view().x.subspan(at, m), sample.view().y.subspan(at, m),
                            sample.view().z.subspan(at, m)};
      project_each(
          cloud, piece, params, direction, run, &index, &fast,
          [&](std::size_t, const Projection& r) { support.local() += static_cast<double>(r.support); });
      index.release_pages();
      if (release) release();
    }
    double supports = 0.0;
    for (double v : support) supports += v;
    // Per query: the points weighed in pass 1 (a leaf of about 128), the far nodes bounded, and the
    // final set's size (the fit); scaled to the subtree's queries.
    const double per_query = (128.0 * static_cast<double>(fast.leaves_weighed) +
                              16.0 * static_cast<double>(fast.nodes_bounded) + 4.0 * supports) /
                             static_cast<double>(sample.size());
    cost[s] = per_query * static_cast<double>(n);
  }
  double total = 0.0;
  for (double c : cost) total += c;
  std::vector<PlanPart> out(std::min(parts, subtrees.size()));
  double done = 0.0;
  std::size_t s = 0;
  for (std::size_t p = 0; p < out.size(); ++p) {
    out[p].part = p;
    out[p].query_first.push_back(blocks.first[s]);
    const double target = total * static_cast<double>(p + 1) / static_cast<double>(out.size());
    const std::size_t must_leave = out.size() - p - 1;  // subtrees the later parts need, one each
    while (s < subtrees.size() - must_leave &&
           (out[p].subtrees.empty() || p + 1 == out.size() || done + 0.5 * cost[s] <= target)) {
      out[p].subtrees.push_back(subtrees[s]);
      out[p].query_first.push_back(blocks.first[s + 1]);
      out[p].points += blocks.first[s + 1] - blocks.first[s];
      out[p].cost += cost[s];
      done += cost[s++];
    }
  }
  return out;
}

void write_plan(const Plan& plan, const PointSpill& spill, const SpatialIndex& index,
                const SortedQueries* queries) {
  std::error_code ec;
  fs::create_directories(plan.dir, ec);
  if (ec) throw OutputError(plan.dir, "cannot create the plan directory: " + ec.message());
  fs::remove(in_dir(plan.dir, "manifest.json"));              // an old plan is incomplete from here on
  for (const auto& entry : fs::directory_iterator(plan.dir))  // and its parts' results are stale
    if (entry.path().filename().string().rfind("part-", 0) == 0) fs::remove(entry.path());
  const CloudView cols = spill.columns();
  const auto release = [&] { spill.release_pages(); };
  write_whole_file(in_dir(plan.dir, "input.x"), cols.x.data(), cols.x.contiguous().size_bytes(), release);
  write_whole_file(in_dir(plan.dir, "input.y"), cols.y.data(), cols.y.contiguous().size_bytes(), release);
  write_whole_file(in_dir(plan.dir, "input.z"), cols.z.data(), cols.z.contiguous().size_bytes(), release);
  index.save(plan.dir);
  if (queries)
    write_whole_file(in_dir(plan.dir, kQueriesFile), queries->records.data(), queries->view().size_bytes(),
                     [&] { queries->records.release(); });
  nlohmann::ordered_json parts = nlohmann::json::array();
  for (const PlanPart& p : plan.parts) {
    nlohmann::ordered_json subtrees = nlohmann::json::array();
    for (std::size_t k = 0; k < p.subtrees.size(); ++k)
      subtrees.push_back({p.subtrees[k].node, p.subtrees[k].begin, p.subtrees[k].end, p.query_first[k],
                          p.query_first[k + 1]});
    parts.push_back({{"part", p.part}, {"points", p.points}, {"cost", p.cost}, {"subtrees", subtrees}});
  }
  nlohmann::ordered_json manifest = {{"format", kFormat},
                                     {"id", plan.id.empty() ? new_plan_id() : plan.id},
                                     {"job", plan.projects() ? "project" : "thin"},
                                     {"input", plan.input},
                                     {"input_bytes", plan.input_bytes},
                                     {"points", plan.points},
                                     {"params", to_json(plan.params)}};
  if (plan.scan) manifest["scan"] = *plan.scan;
  if (plan.projects()) {
    manifest["queries"] = {{"input", plan.queries_input}, {"count", plan.queries}};
    manifest["direction"] =
        plan.direction ? nlohmann::ordered_json{plan.direction->x(), plan.direction->y(), plan.direction->z()}
                       : nlohmann::ordered_json(nullptr);
  }
  manifest["parts"] = parts;
  write_json(in_dir(plan.dir, "manifest.json"), manifest);
}

Plan read_plan(const std::string& dir) {
  const std::string path = in_dir(dir, "manifest.json");
  const nlohmann::json j = read_json(path);
  try {
    if (j.at("format").get<std::string>() != kFormat) throw InputError(path, "", "not a plan of this lsproj");
    Plan p;
    p.dir = dir;
    p.id = j.at("id").get<std::string>();
    p.input = j.at("input").get<std::string>();
    p.input_bytes = j.at("input_bytes").get<std::uint64_t>();
    p.points = j.at("points").get<std::size_t>();
    if (j.contains("scan")) p.scan = j.at("scan").get<std::size_t>();
    p.params = engine_params_from(j.at("params"));
    if (j.at("job").get<std::string>() == "project") {
      p.queries_input = j.at("queries").at("input").get<std::string>();
      p.queries = j.at("queries").at("count").get<std::size_t>();
      if (!j.at("direction").is_null()) {
        const auto& d = j.at("direction");
        p.direction = Vec3(d.at(0).get<double>(), d.at(1).get<double>(), d.at(2).get<double>());
      }
    }
    const std::uint64_t queries = p.projects() ? p.queries : p.points;
    for (const auto& jp : j.at("parts")) {
      PlanPart part;
      part.part = jp.at("part").get<std::size_t>();
      part.points = jp.at("points").get<std::size_t>();
      part.cost = jp.at("cost").get<double>();
      for (const auto& s : jp.at("subtrees")) {
        part.subtrees.push_back(
            {s.at(0).get<std::size_t>(), s.at(1).get<std::uint32_t>(), s.at(2).get<std::uint32_t>()});
        if (part.query_first.empty()) part.query_first.push_back(s.at(3).get<std::uint64_t>());
        part.query_first.push_back(s.at(4).get<std::uint64_t>());
      }
      if (part.subtrees.empty() || part.query_end() > queries ||
          part.query_end() - part.query_begin() != part.points || part.part != p.parts.size())
        throw InputError(path, "", "part " + std::to_string(p.parts.size()) + " is inconsistent");
      p.parts.push_back(std::move(part));
    }
    return p;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, "", std::string("not a complete plan manifest: ") + e.what());
  }
}

std::string part_results_path(const Plan& plan, std::size_t part) {
  char name[32];
  std::snprintf(name, sizeof name, plan.projects() ? "part-%04zu.proj" : "part-%04zu.xyz64", part);
  return in_dir(plan.dir, name);
}

std::string part_report_path(const Plan& plan, std::size_t part) {
  char name[32];
  std::snprintf(name, sizeof name, "part-%04zu.json", part);
  return in_dir(plan.dir, name);
}

RunStats run_part(const Plan& plan, std::size_t part, const RunOptions& options, FastCounters* counters,
                  FarReads* far, double* seconds) {
  if (part >= plan.parts.size())
    throw InputError(
        in_dir(plan.dir, "manifest.json"), "",
        "the plan has parts 0 to " + std::to_string(plan.parts.size() - 1) + ", not " + std::to_string(part));
  const auto start = std::chrono::steady_clock::now();
  const SpatialIndex index = SpatialIndex::open(plan.dir);
  std::vector<MappedBuffer> cols;
  for (const char* name : {"input.x", "input.y", "input.z"})
    cols.push_back(map_plan_file(plan, name, std::uint64_t{plan.points} * sizeof(double), "point count"));
  const CloudView cloud = input_columns(cols, plan.points);
  const PlanPart& p = plan.parts[part];
  const auto release_columns = [&] {
    for (const auto& c : cols) c.release();
  };
  std::vector<std::uint8_t> results(p.points * plan.result_bytes());
  RunStats total;
  if (plan.projects()) {
    const MappedBuffer sorted = map_sorted_queries(plan);
    auto* out = reinterpret_cast<ProjectionRecord*>(results.data());
    total = project_sorted(
        cloud, index, sorted.as<const QueryRecord>(plan.queries), p.blocks(), p.query_begin(), p.query_end(),
        kProjectPiece, plan.params, plan.direction, options, counters, far,
        [&] {
          release_columns();
          sorted.release();
        },
        [&](std::uint32_t, const ProjectionRecord& r) { *out++ = r; });
  } else {
    auto* out = reinterpret_cast<double*>(results.data());
    total = project_index_range(cloud, index, p.begin(), p.end(), kProjectPiece, plan.params, options,
                                counters, far, release_columns, [&](std::size_t k, const Vec3& moved) {
                                  out[3 * k] = moved.x();
                                  out[3 * k + 1] = moved.y();
                                  out[3 * k + 2] = moved.z();
                                });
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (seconds) *seconds = secs;
  write_atomically(part_results_path(plan, part), results.data(), results.size());
  write_json(part_report_path(plan, part), {{"plan", plan.id},
                                            {"part", part},
                                            {"points", p.points},
                                            {"cost", p.cost},
                                            {"seconds", secs},
                                            {"queries_per_second", static_cast<double>(p.points) / secs}});
  return total;
}

void check_parts(const Plan& plan) {
  std::string problems;
  for (const PlanPart& p : plan.parts) {
    const std::string why = [&]() -> std::string {
      const std::string report = part_report_path(plan, p.part), results = part_results_path(plan, p.part);
      if (!fs::exists(report) || !fs::exists(results)) return "missing";
      try {
        const nlohmann::json j = read_json(report);
        if (j.at("plan").get<std::string>() != plan.id)
          return "from another plan (" + j.at("plan").get<std::string>() + ")";
      } catch (const std::exception&) {
        return "its report is unreadable";
      }
      if (fs::file_size(results) != p.points * plan.result_bytes()) return "incomplete";
      return "";
    }();
    if (!why.empty())
      problems += (problems.empty() ? "" : ", ") + ("part " + std::to_string(p.part) + " " + why);
  }
  if (!problems.empty()) throw InputError(plan.dir, "", "cannot merge: " + problems + " (rerun those parts)");
}

MappedBuffer gather_parts(const Plan& plan) {
  check_parts(plan);
  MappedBuffer moved(plan.dir, std::uint64_t{plan.points} * 3 * sizeof(double));
  auto* out = static_cast<char*>(moved.data());
  for (const PlanPart& p : plan.parts) {
    const MappedBuffer part = MappedBuffer::read_only(part_results_path(plan, p.part));
    std::memcpy(out + std::uint64_t{p.begin()} * 3 * sizeof(double), part.data(), part.size());
    part.release();
    moved.release();
  }
  return moved;
}

void gather_projections(const Plan& plan, InputOrder& results) {
  check_parts(plan);
  const MappedBuffer sorted = map_sorted_queries(plan);
  const auto queries = sorted.as<const QueryRecord>(plan.queries);
  for (const PlanPart& p : plan.parts) {
    const MappedBuffer part = MappedBuffer::read_only(part_results_path(plan, p.part));
    const auto* r = static_cast<const ProjectionRecord*>(part.data());
    for (std::uint64_t k = 0; k < p.points; ++k) {
      const std::uint32_t id = queries[p.query_begin() + k].id;
      if (id >= plan.queries)
        throw InputError(in_dir(plan.dir, kQueriesFile), "", "a query index out of range");
      results.put(id, r + k);
    }
    part.release();
    sorted.release();
  }
  results.finish();
}

}  // namespace lsproj
