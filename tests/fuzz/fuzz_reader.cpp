// libFuzzer harness for one reader, chosen at build time by the file extension it reads
// (LSPROJ_FUZZ_EXT: ".ply", ".xyz", ".csv", ".las", ".laz", ".e57", ".pgm", ".png", ".json", ".txt").
// Each input is written to a scratch file of that extension and read as the CLI reads it: through
// the bounded readers, ending with the data read or an InputError. Anything else (a crash, a
// sanitizer report, another exception, an allocation over -malloc_limit_mb, a time-out) is a
// finding, and so is a broken invariant (an abort):
// - a cloud read in chunks of 7 points has the columns, bit for bit, of one read in chunks of 65,536;
// - LAS and LAZ: what was read, written again as LAZ and read back, gives the columns the same cloud
//   gives written as LAS and read back (the LAZ coding loses nothing the records hold).
#include <lsproj/errors.hpp>
#include "io/bspline.hpp"
#include "io/format.hpp"
#include "io/image.hpp"
#include "io/transform.hpp"

#include <unistd.h>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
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

bool same_columns(const lsproj::Cloud& a, const lsproj::Cloud& b) {
  const auto same = [](const void* p, const void* q, std::size_t bytes) {
    return bytes == 0 || std::memcmp(p, q, bytes) == 0;
  };
  if (a.size() != b.size() || a.attributes.size() != b.attributes.size()) return false;
  const std::size_t n = a.size() * sizeof(double);
  if (!same(a.x.data(), b.x.data(), n) || !same(a.y.data(), b.y.data(), n) ||
      !same(a.z.data(), b.z.data(), n))
    return false;
  for (std::size_t k = 0; k < a.attributes.size(); ++k) {
    const auto &p = a.attributes[k], &q = b.attributes[k];
    if (p.name() != q.name() || p.type() != q.type() ||
        !same(p.raw(0), q.raw(0), a.size() * lsproj::size_of(p.type())))
      return false;
  }
  return true;
}

// The cloud written to `ext` with the layout it was read with, and read back (nullopt where the
// writer refuses it: a coordinate beyond what the header's scale and offset can hold).
std::optional<lsproj::Cloud> written_and_read(const lsproj::io::LoadedCloud& c, const char* ext) {
  const std::string path = scratch_path() + ext;
  try {
    lsproj::io::write_cloud(path, c.cloud, c.layout);
  } catch (const lsproj::OutputError&) {
    return std::nullopt;
  }
  return lsproj::io::read_cloud(path).cloud;
}

void read_as_the_cli_does(const std::string& path) {
  constexpr std::string_view ext = LSPROJ_FUZZ_EXT;
  if (ext == ".pgm" || ext == ".png") {
    lsproj::io::read_grey_image(path);
  } else if (ext == ".json") {
    lsproj::io::read_bspline(path);
  } else if (ext == ".txt") {
    lsproj::io::read_transform(path);
  } else {
    const auto small = lsproj::io::read_cloud(path, 7);  // small chunks: every chunk boundary is exercised
    const auto large = lsproj::io::read_cloud(path, 1 << 16);
    if (!same_columns(small.cloud, large.cloud)) std::abort();
    if (ext == ".las" || ext == ".laz") {
      const auto laz = written_and_read(large, ".laz"), las = written_and_read(large, ".las");
      if (laz.has_value() != las.has_value() || (laz && !same_columns(*laz, *las))) std::abort();
    }
  }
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
