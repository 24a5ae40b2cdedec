// Shared test helpers: a scratch directory, small clouds, whole-file reads, and the reference
// implementation of spec §4 written as literally as possible (sets of points, weights recomputed).
#pragma once

#include <lsproj/cloud.hpp>
#include "engine/lsp.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <utility>
#include <vector>

namespace lsproj::test {

// A fresh empty directory for one test case.
std::string temp_dir(const std::string& name);
std::string read_bytes(const std::string& path);
// A JSON file (a report) parsed whole.
nlohmann::json read_json(const std::string& path);
void write_bytes(const std::string& path, const std::string& bytes);
bool exists(const std::string& path);
// Files in dir (names only), to check that nothing was left behind.
std::vector<std::string> list_dir(const std::string& dir);

Cloud make_cloud(const std::vector<Vec3>& points);
// A regular n x n grid in the plane z = 0 with spacing 1, centred on the origin.
Cloud grid_plane(int n);

struct LiteralResult {
  Vec3 point;
  std::uint32_t K;
  std::size_t support;
  StopReason stop;
  std::vector<std::size_t> set_sizes;
};
// Spec §4 line by line: the plain formula 1 / (1 + (d/h)^4), sums over explicit point lists.
LiteralResult literal_point_lsp(const std::vector<Vec3>& cloud, const Vec3& p, const EngineParams& params);

// c0 and c = sum alpha_i (p_i - q) over points [begin, end) of the columns, added term by term in
// index order to `c0` and `c`: the brute force the far-field bounds are checked against.
void add_direct_sums(const CloudView& pts, std::uint32_t begin, std::uint32_t end, const double q[3],
                     const kernels::WeightScale& scale, double& c0, double c[3]);

// How far c lies outside the box mid +- half (0 inside). The far-field bounds hold c in such a box
// plus a ball: this distance must not exceed the ball's radius.
double outside_box(const double c[3], const double mid[3], const double half[3]);

// PDAL's reference LAS/LAZ files (../shared/data/pdal-las beside the checkout, or $LSPROJ_PDAL_DIR).
std::string pdal_dir();

// The node_modules of the independent decoders (laz-perf, web-e57) scripts/decoders.sh installs
// in the build directory.
std::string decoder_modules();

// E57 files to edit (../shared/data/e57 beside the checkout, or $LSPROJ_E57_DIR): the reference
// files' directory; every page's CRC-32C recomputed after an edit (so that the edit, not the CRC,
// is what the reader meets); a file's logical bytes (its pages without their CRCs); a file of the
// logical bytes `head` (file header and binary sections, physical offsets kept) followed by `xml`,
// the header's XML offset and lengths set; a file's head and XML, as that builder takes them.
std::string e57_dir();
std::string with_crcs(std::string bytes);
std::string logical_bytes(const std::string& file);
std::string e57_with_xml(const std::string& head, const std::string& xml);
std::pair<std::string, std::string> e57_head_and_xml(const std::string& file);

// CI=true: what the suite needs to be complete must be there.
bool under_ci();
// Whether a case can go on: true where `present`. Otherwise the case is skipped for `what`
// (the suite then exits 77, ctest's "skipped", if nothing failed), only as its first act: after
// a check, or under CI=true, it is a failure instead. Call it first and return when it is false.
bool available(bool present, const std::string& what);
// The same for what this machine cannot do (one instruction set, no tmpfs to fill): a skip under CI
// too, with the same rule that it comes before any check.
bool runs_here(bool possible, const std::string& what);

// The lsproj binary of this build, for cases that run it as its own process.
std::string lsproj_binary();

// Runs the CLI in-process, capturing nothing; returns the exit code.
int run_cli(const std::vector<std::string>& args);

}  // namespace lsproj::test
