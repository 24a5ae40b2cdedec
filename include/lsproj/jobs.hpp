// Whole-file jobs, one call each: what the CLI's thin, project, normals, plan, merge and a cluster
// part run, with the same output bytes. A job reads its input in chunks and goes out of core (spilled
// coordinates, an index built subtree by subtree, results put back into input order) when the
// in-memory job would not fit its memory budget; its output is written atomically or not at all.
//
//   lsproj::JobOptions job;
//   job.memory_budget = 64u << 20;  // 64 MiB: a larger scan is thinned out of core
//   lsproj::thin_file("scan.laz", "thinned.laz", {}, job);
#pragma once

#include <lsproj/cloud.hpp>
#include <lsproj/operations.hpp>
#include <lsproj/params.hpp>
#include <lsproj/projection.hpp>

#include <array>
#include <atomic>
#include <cstddef>
#include <functional>
#include <optional>
#include <string>

namespace lsproj {

// The share of physical memory a job plans for when JobOptions::memory_budget is 0.
inline constexpr double kDefaultMemoryShare = 0.9;

struct JobOptions {
  // Worker threads; unset: OMP_NUM_THREADS, else SLURM_CPUS_PER_TASK, else every hardware thread
  // (the report's threads_from says which).
  std::optional<int> threads;
  // Bytes the job may plan for; 0: kDefaultMemoryShare of physical memory. thin and project run out of
  // core past it (the fast path only: not with exact); other jobs over it throw UsageError before the
  // index is built, naming the smallest budget that works.
  std::size_t memory_budget = 0;
  // Where an out-of-core job keeps its temporary files (unlinked as soon as created); empty: the
  // output's directory.
  std::string temp_dir;
  std::size_t chunk_points = 65536;  // points per read and write
  std::size_t block_size = 256;      // queries per scheduler task; results do not depend on it
  bool exact = false;                // the direct evaluation of spec §4 for every query
  // Where the job's cloud is an E57 file (the input; project's cloud, not its queries; register's two
  // clouds), the one scan read, numbered from 0; unset: every scan, posed and merged. A plan keeps it
  // for its parts and its merge.
  std::optional<std::size_t> scan;
  // Where set, the job's report (the JSON of JobReport::json) is written there; the file is opened
  // before the work, so an unwritable path fails first.
  std::string report;
  // Called from one thread at a time with the stage ("reading", "reading queries", "indexing
  // (subtrees)", "projecting", "writing"), the count done and the total (0 while unknown).
  std::function<void(const std::string& stage, std::size_t done, std::size_t total)> progress;
  // Read between chunks and blocks of queries: once true, the job throws Cancelled, leaving no output.
  const std::atomic<bool>* cancel = nullptr;
};

// What a job resolved and did; `json` holds all of it, as the CLI's --report writes it (command,
// files, threads, parameters, memory, projection statistics, out-of-core traffic, seconds per stage).
struct JobReport {
  ResolvedParams params;
  RunStats stats;
  std::size_t points = 0;  // points of the cloud (a part: its queries)
  bool out_of_core = false;
  std::string json;
};

// Every point of `input` moved to its projection onto the cloud (spec §5.1), written to `output` in
// the format its extension names with the input's attributes and header.
JobReport thin_file(const std::string& input, const std::string& output, const Params& params = {},
                    const JobOptions& job = {});

// Each point of `queries` projected onto `cloud` (PointLSP, or DP along *direction): `output` holds
// p*, nx ny nz, t, iterations, support and stop per query, in query order.
JobReport project_file(const std::string& cloud, const std::string& queries, const std::string& output,
                       const Params& params = {}, const JobOptions& job = {},
                       const std::optional<Vec3>& direction = std::nullopt);

// Oriented normals (spec §5.2): `input` written to `output` with nx ny nz (float32, added or
// overwritten); LAS has no normal fields (UsageError). In memory only.
JobReport normals_file(const std::string& input, const std::string& output, const Params& params = {},
                       const NormalOptions& options = {}, const JobOptions& job = {});

// `input` converted to the format `output`'s extension names, every attribute the target holds kept
// (the report's attributes_dropped names the others); between files of one format the header, its
// records and the encoding stay.
JobReport translate_file(const std::string& input, const std::string& output, const JobOptions& job = {});

// A curve onto a cloud (spec §5.3) from files: `curve` a polyline (any point format, sampled by arc
// length) or a B-spline (.json: degree, knots, control_points); `output` (JSON) holds the samples,
// their projections, the smoothed points and the interpolating B-spline, sampled_output that
// B-spline at 10 x samples points.
struct CurveFileOptions {
  std::size_t samples = 200;   // points along the curve, in [4, 10^7]
  double smoothing = 1.0;      // lambda of the fairing of the projected points
  std::string sampled_output;  // empty: `output` with .xyz
};
JobReport curve_file(const std::string& cloud, const std::string& curve, const std::string& output,
                     const Params& params = {}, const CurveFileOptions& options = {},
                     const JobOptions& job = {});

// A scan region to a CAD surface (docs/surface.md): the points of `cloud` inside the closed polyline
// `boundary` (any point format, in order) fitted with a B-spline surface (fit_surface). `output`
// (JSON) holds degree_u, degree_v, knots_u, knots_v, control_points (count_u rows of count_v
// [x, y, z]) and the report; the optional files hold the same surface (its numbers rounded to the
// 10 significant digits a STEP file keeps, io/cad.hpp): STEP (AP214), IGES (entity 128), a
// triangulated evaluation (PLY) and the points used with their u, v and distance (PLY).
struct SurfaceFileOptions {
  SurfaceOptions surface;
  std::string step, iges, mesh, points;  // empty: not written
  std::size_t mesh_resolution = 0;       // quads per side of the mesh; 0: 8 per knot span, at least 64
};
JobReport surface_file(const std::string& cloud, const std::string& boundary, const std::string& output,
                       const Params& params = {}, const SurfaceFileOptions& options = {},
                       const JobOptions& job = {});

// The contour of an image (spec §5.4; PGM or PNG): the pixels at or above the threshold as a 2-D
// cloud, a circle projected onto it round after round; `output` (JSON) holds the start and final
// curves, the rounds and the closed B-spline, `picture` (PNG) the contour drawn over the image.
struct ContourFileOptions {
  double threshold = 128;                       // 0-255
  bool boundary = false;                        // only the thresholded region's boundary pixels
  std::optional<std::array<double, 3>> circle;  // cx, cy, r in pixels; unset: about the cloud's box
  std::string picture;                          // empty: `output` with .png
  ContourOptions contour;
};
JobReport contour_file(const std::string& image, const std::string& output, const ContourFileOptions& options,
                       const Params& params = {}, const JobOptions& job = {});

// Rigid registration (spec §5.5) of the source cloud onto the target: `output` holds the 4 x 4
// transform (text, one row a line), the report its RMS and iterations.
struct RegisterFileOptions {
  IcpOptions icp;
  std::string initial_transform;  // a 4 x 4 transform file to start from; empty: icp.initial
};
JobReport register_files(const std::string& source, const std::string& target, const std::string& output,
                         const Params& params = {}, const RegisterFileOptions& options = {},
                         const JobOptions& job = {});

// A job split for a cluster (docs/cluster.md): plan_job writes the shared part into plan_dir (the
// input's coordinates, the index, the resolved parameters, `parts` balanced parts; with `queries`, a
// projection of those points instead of a thinning), run_plan_part runs one part on any node that
// sees plan_dir, merge_plan writes what thin_file (or project_file) would have, byte for byte.
JobReport plan_job(const std::string& input, const std::string& plan_dir, std::size_t parts,
                   const Params& params = {}, const JobOptions& job = {}, const std::string& queries = {},
                   const std::optional<Vec3>& direction = std::nullopt);
// part unset: SLURM_ARRAY_TASK_ID (UsageError where neither is there).
JobReport run_plan_part(const std::string& plan_dir, std::optional<std::size_t> part = std::nullopt,
                        const JobOptions& job = {});
JobReport merge_plan(const std::string& plan_dir, const std::string& output, const JobOptions& job = {});

// Bytes from "4G", "512M", "1.5T", "100000" (K, M, G, T are powers of 1024); 0 where it is not a size.
std::size_t parse_memory_size(const std::string& text);

}  // namespace lsproj
