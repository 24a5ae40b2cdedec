// MeshLab's MLS projections of a whole cloud onto itself, as a MeshLab user runs them in batch:
// `meshlabserver` (Debian's `meshlab`) under `xvfb-run`, a filter script that computes the normals
// from 30 neighbours (MeshLab's point-set normals, oriented over their neighbour graph) and then
// projects every point by "MLS projection (APSS)" (algebraic spheres, spherical parameter 1) or
// "MLS projection (RIMLS)" (robust implicit MLS, sharpness 0.75, 3 refitting passes), each at a
// filter scale relative to MeshLab's own per-point spacing. MeshLab runs on one thread and holds
// single floats. The time is the whole process's: reading, normals, projection and writing.
#pragma once

#include <lsproj/cloud.hpp>
#include <lsproj/io.hpp>

#include "peer_smoothing.hpp"

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace lsproj::perf {

enum class MeshlabMls { apss, rimls };

inline bool meshlab_available() {
  return std::system("command -v meshlabserver >/dev/null 2>&1 && command -v xvfb-run >/dev/null 2>&1") == 0;
}

namespace meshlab_detail {

inline std::string script(MeshlabMls variant, double filter_scale, int normal_neighbours) {
  std::ostringstream s;
  s << "<!DOCTYPE FilterScript>\n<FilterScript>\n"
    << " <filter name=\"Compute normals for point sets\">\n"
    << "  <Param type=\"RichInt\" value=\"" << normal_neighbours << "\" name=\"K\"/>\n"
    << "  <Param type=\"RichInt\" value=\"0\" name=\"smoothIter\"/>\n"
    << "  <Param type=\"RichBool\" value=\"false\" name=\"flipFlag\"/>\n"
    << "  <Param type=\"RichPoint3f\" x=\"0\" y=\"0\" z=\"0\" name=\"viewPos\"/>\n"
    << " </filter>\n"
    << " <filter name=\"MLS projection (" << (variant == MeshlabMls::apss ? "APSS" : "RIMLS") << ")\">\n"
    << "  <Param type=\"RichMesh\" value=\"0\" name=\"ControlMesh\"/>\n"
    << "  <Param type=\"RichMesh\" value=\"0\" name=\"ProxyMesh\"/>\n"
    << "  <Param type=\"RichBool\" value=\"false\" name=\"SelectionOnly\"/>\n"
    << "  <Param type=\"RichFloat\" value=\"" << filter_scale << "\" name=\"FilterScale\"/>\n"
    << "  <Param type=\"RichFloat\" value=\"0.0001\" name=\"ProjectionAccuracy\"/>\n"
    << "  <Param type=\"RichInt\" value=\"15\" name=\"MaxProjectionIters\"/>\n";
  if (variant == MeshlabMls::apss)
    s << "  <Param type=\"RichFloat\" value=\"1\" name=\"SphericalParameter\"/>\n"
      << "  <Param type=\"RichBool\" value=\"true\" name=\"AccurateNormal\"/>\n";
  else
    s << "  <Param type=\"RichFloat\" value=\"0.75\" name=\"SigmaN\"/>\n"
      << "  <Param type=\"RichInt\" value=\"3\" name=\"MaxRefittingIters\"/>\n";
  s << "  <Param type=\"RichInt\" value=\"0\" name=\"MaxSubdivisions\"/>\n"
    << "  <Param type=\"RichFloat\" value=\"2\" name=\"ThAngleInDegree\"/>\n"
    << " </filter>\n</FilterScript>\n";
  return s.str();
}

}  // namespace meshlab_detail

inline Smoothed meshlab_mls_smooth(const Cloud& cloud, MeshlabMls variant, double filter_scale,
                                   int normal_neighbours = 30) {
  namespace fs = std::filesystem;
  char pattern[] = "/tmp/lsproj-meshlab-XXXXXX";
  if (!mkdtemp(pattern)) throw std::runtime_error("cannot make a temporary directory for MeshLab");
  const fs::path dir = pattern;
  const std::string in = dir / "in.ply", out = dir / "out.ply", mlx = dir / "filter.mlx", log = dir / "log";
  lsproj::write(in, cloud);
  std::ofstream(mlx) << meshlab_detail::script(variant, filter_scale, normal_neighbours);
  const std::string command =
      "xvfb-run -a meshlabserver -i " + in + " -o " + out + " -s " + mlx + " >" + log + " 2>&1";
  const auto t0 = std::chrono::steady_clock::now();
  const int rc = std::system(command.c_str());
  Smoothed s{{}, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()};
  if (rc != 0) throw std::runtime_error("meshlabserver failed (" + std::to_string(rc) + "): see " + log);
  // MeshLab writes the points in their order, as single floats, with an empty face element.
  const Cloud projected = lsproj::read(out).cloud;
  if (projected.size() != cloud.size())
    throw std::runtime_error("MeshLab's output " + out + " has " + std::to_string(projected.size()) +
                             " points, not " + std::to_string(cloud.size()));
  s.points.reserve(projected.size());
  for (std::size_t i = 0; i < projected.size(); ++i) s.points.push_back(projected.point(i));
  fs::remove_all(dir);
  return s;
}

}  // namespace lsproj::perf
