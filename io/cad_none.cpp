// io/cad.hpp in a build without OpenCASCADE.
#include "io/cad.hpp"

#include <lsproj/errors.hpp>

namespace lsproj::io {

namespace {
[[noreturn]] void unavailable() {
  throw UsageError(
      "this lsproj was built without OpenCASCADE: STEP and IGES need it (apt-get install "
      "libocct-data-exchange-dev libocct-modeling-algorithms-dev, then reconfigure and rebuild)");
}
}  // namespace

bool cad_available() {
  return false;
}
std::string step_text(const BSplineSurface&, const std::string&) {
  unavailable();
}
std::string iges_text(const BSplineSurface&, const std::string&) {
  unavailable();
}
BSplineSurface read_cad_surface(const std::string&) {
  unavailable();
}

}  // namespace lsproj::io
