// libFuzzer harness for one reader, chosen at build time by the file extension it reads
// (LSPROJ_FUZZ_EXT: ".ply", ".xyz", ".csv", ".las", ".pgm", ".png", ".json", ".txt"). Each input
// is written to a scratch file of that extension and read as the CLI reads it: through the
// bounded readers, ending with the data read or an InputError. Anything else (a crash, a sanitizer
// report, another exception, an allocation over -malloc_limit_mb, a time-out) is a finding.
#include <lsproj/errors.hpp>
#include "io/bspline.hpp"
#include "io/format.hpp"
#include "io/image.hpp"
#include "io/transform.hpp"

#include <unistd.h>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

namespace {

const std::string& scratch_path() {
  static const std::string path = [] {
    const char* dir = std::getenv("LSPROJ_FUZZ_TMP");
    return std::string(dir ? dir : "/tmp") + "/lsproj-fuzz-" + std::to_string(::getpid()) + LSPROJ_FUZZ_EXT;
  }();
  return path;
}

void read_as_the_cli_does(const std::string& path) {
  constexpr std::string_view ext = LSPROJ_FUZZ_EXT;
  if (ext == ".pgm" || ext == ".png")
    lsproj::io::read_grey_image(path);
  else if (ext == ".json")
    lsproj::io::read_bspline(path);
  else if (ext == ".txt")
    lsproj::io::read_transform(path);
  else
    lsproj::io::read_cloud(path, 7);  // small chunks: every chunk boundary is exercised
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path = scratch_path();
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (size && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  try {
    read_as_the_cli_does(path);
  } catch (const lsproj::InputError& e) {
    if (std::string_view(e.what()).substr(0, path.size()) != path) std::abort();  // must name the file
  }
  return 0;
}
