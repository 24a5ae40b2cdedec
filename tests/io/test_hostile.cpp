// Hostile files against every reader: each case of the hardening issue and the like. Each must
// end with the points read or an InputError naming the file, and (outside sanitizer builds, whose
// shadow memory inflates it) with a peak resident memory of at most a few times the file's size
// plus a fixed allowance, measured in a forked child. Inputs the fuzzers ever failed on live in
// tests/fuzz/regressions/ and are replayed here too.
#include <lsproj/errors.hpp>
#include "io/bspline.hpp"
#include "io/format.hpp"
#include "io/image.hpp"
#include "io/las.hpp"
#include "io/transform.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <thread>

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

using namespace lsproj;

namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kMeasureMemory = false;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kMeasureMemory = false;
#else
constexpr bool kMeasureMemory = true;
#endif
#else
constexpr bool kMeasureMemory = true;
#endif

// The readers by the kind of file, as the CLI calls them.
void read_any(const std::string& path) {
  const auto ext = std::filesystem::path(path).extension().string();
  if (ext == ".pgm" || ext == ".png")
    io::read_grey_image(path);
  else if (ext == ".json")
    io::read_bspline(path);
  else if (ext == ".txt")
    io::read_transform(path);
  else
    io::read_cloud(path);
}

struct Outcome {
  int status = -1;     // 0 read, 3 InputError naming the file, 4 another exception, else a crash
  long peak_kb = 0;    // the child's maximum resident set size
  double seconds = 0;  // wall time of the child
  std::string message;
};

// Runs read_any(path) in a forked child; `feed`, if given, runs in a thread of the child first
// (a FIFO's writer).
Outcome run_reader(const std::string& path, const std::function<void()>& feed = {}) {
  int pipefd[2];
  REQUIRE(::pipe(pipefd) == 0);
  const auto start = std::chrono::steady_clock::now();
  std::fflush(nullptr);  // the child must not print what the parent had buffered
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    ::close(pipefd[0]);
    std::thread writer;
    if (feed) writer = std::thread(feed);
    int code = 0;
    std::string message;
    try {
      read_any(path);
    } catch (const InputError& e) {
      message = e.what();
      code = message.rfind(path, 0) == 0 ? 3 : 4;
    } catch (const std::exception& e) {
      message = e.what();
      code = 4;
    }
    if (write(pipefd[1], message.data(), message.size()) < 0) code = 5;
    ::_exit(code);  // the writer thread, if any, ends with the process
  }
  ::close(pipefd[1]);
  Outcome out;
  char buf[4096];
  for (ssize_t n; (n = ::read(pipefd[0], buf, sizeof buf)) > 0;)
    out.message.append(buf, static_cast<std::size_t>(n));
  ::close(pipefd[0]);
  int status = 0;
  struct rusage usage {};
  REQUIRE(::wait4(pid, &status, 0, &usage) == pid);
  out.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  out.peak_kb = usage.ru_maxrss;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

// The peak of a child reading a one-line file, forked from this process as it is now (a child's
// resident set starts with the parent's pages). Its directory is this process's own: ctest runs the
// hostile cases in parallel processes, and each would otherwise empty the others' directory.
long baseline_kb() {
  const auto dir = test::temp_dir("hostile_baseline_" + std::to_string(::getpid()));
  test::write_bytes(dir + "/a.xyz", "0 0 0\n");
  return run_reader(dir + "/a.xyz").peak_kb;
}

// Ends with exit 0 or 3 (the message naming the file) and memory bounded by the file.
void check_bounded(const std::string& path, std::uint64_t file_bytes, const std::string& expect = "") {
  const Outcome o = run_reader(path);
  const long base = baseline_kb();
  // One line per case for docs/fuzzing.md: the file, its size, exit, seconds, peak over the baseline.
  MESSAGE("hostile " << std::filesystem::path(path).filename().string() << " " << file_bytes << " B: exit "
                     << o.status << ", " << o.seconds << " s, peak " << o.peak_kb - base
                     << " kB over the baseline");
  INFO(path << ": " << o.message);
  CHECK((o.status == 0 || o.status == 3));
  if (!expect.empty()) CHECK(o.message.find(expect) != std::string::npos);
  if (kMeasureMemory) {
    const long allowed = base + static_cast<long>(3 * file_bytes / 1024) + 48 * 1024;
    CHECK_MESSAGE(o.peak_kb <= allowed, "peak " << o.peak_kb << " kB, allowed " << allowed << " kB");
  }
}

void check_file(const std::string& path, const std::string& bytes, const std::string& expect = "") {
  test::write_bytes(path, bytes);
  check_bounded(path, bytes.size(), expect);
}

std::string repeat(const std::string& s, std::size_t n) {
  std::string r;
  for (std::size_t i = 0; i < n; ++i) r += s;
  return r;
}

// A PNG chunk with its CRC (ISO 3309, as PNG specifies).
std::string png_chunk(const std::string& type, const std::string& data) {
  std::uint32_t crc = 0xffffffffu;
  for (const char ch : type + data) {
    crc ^= static_cast<std::uint8_t>(ch);
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
  }
  crc = ~crc;
  auto be32 = [](std::uint32_t v) {
    return std::string{static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8),
                       static_cast<char>(v)};
  };
  return be32(static_cast<std::uint32_t>(data.size())) + type + data + be32(crc);
}

std::string las_header(std::uint32_t vlr_count, std::uint32_t point_offset) {
  std::string h(227, '\0');
  std::memcpy(h.data(), "LASF", 4);
  h[24] = 1;
  h[25] = 2;
  const std::uint16_t header_size = 227, record = 20;
  std::memcpy(h.data() + 94, &header_size, 2);
  std::memcpy(h.data() + 96, &point_offset, 4);
  std::memcpy(h.data() + 100, &vlr_count, 4);
  h[104] = 0;
  std::memcpy(h.data() + 105, &record, 2);
  const double scale = 0.01;
  for (int a = 0; a < 3; ++a) std::memcpy(h.data() + 131 + 8 * a, &scale, 8);
  return h;
}

}  // namespace

TEST_CASE("hostile images: huge or wrapping sizes, truncation, lies about the data") {
  const auto dir = test::temp_dir("hostile_images");
  check_file(dir + "/wrap.pgm", "P5 658808357956 616003675 255\n" + std::string(64, 'x'), "out of range");
  check_file(dir + "/zero_width.pgm", "P5 549755813888 33554432 255\n" + std::string(64, 'x'),
             "out of range");
  check_file(dir + "/big.pgm", "P5 8192 8192 255\n" + std::string(64, 'x'), "truncated");
  check_file(dir + "/big16.pgm", "P5 8192 8192 65535\n" + std::string(64, 'x'), "truncated");
  check_file(dir + "/ascii.pgm", "P2 8192 8192 255\n1 2 3\n", "truncated");
  check_file(dir + "/comment.pgm", "P2 #" + std::string(100000, 'c'), "longer than the limit");
  check_file(dir + "/digits.pgm", "P2 " + std::string(100, '9') + " 1 255\n", "out of range");
  // PNGs whose header claims 8192 x 8192 (grey, 8 and 16 bits; RGBA 16 bits) with no data behind it.
  for (const char* kind : {"\x08\x00", "\x10\x00", "\x10\x06"}) {
    const std::string ihdr =
        std::string("\0\0\x20\0\0\0\x20\0", 8) + std::string(kind, 2) + std::string(3, '\0');
    const std::string png = std::string("\x89PNG\r\n\x1a\n", 8) + png_chunk("IHDR", ihdr) +
                            png_chunk("IDAT", std::string(16, '\0')) + png_chunk("IEND", "");
    check_file(dir + "/claims.png", png, "more than the file's");
  }
}

TEST_CASE("hostile curve JSON: numbers beyond a double, deep nesting, size") {
  const auto dir = test::temp_dir("hostile_json");
  check_file(dir + "/big.json", "7E777", "out of the range");
  check_file(dir + "/knot.json",
             R"({"degree": 1, "knots": [0, 0, 1e999, 1], "control_points": [[0,0,0],[1,1,1]]})",
             "out of the range");
  check_file(dir + "/deep.json", std::string(100000, '[') + std::string(100000, ']'), "nested deeper");
  check_file(dir + "/degree.json",
             R"({"degree": 4294967297, "knots": [0, 0, 1, 1], "control_points": [[0,0,0],[1,1,1]]})",
             "degree");
  check_file(dir + "/long.json", "[" + repeat("0,", 9 << 20) + "0]", "limit");
}

TEST_CASE("hostile PLY: negative list counts, claimed counts, property counts") {
  const auto dir = test::temp_dir("hostile_ply");
  // A face list whose char count is -1, before the vertices.
  std::string list =
      "ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list char int vertex_indices\n"
      "element vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  list += std::string("\xff", 1) + std::string(12, '\0');
  check_file(dir + "/list.ply", list, "impossible length");
  std::string many = "ply\nformat ascii 1.0\nelement vertex 1000000000\n" +
                     repeat("property float p\n", 20000) +
                     "property float x\nproperty float y\nproperty float z\nend_header\n";
  check_file(dir + "/properties.ply", many, "limit of 4096 properties");
  std::string claimed = "ply\nformat ascii 1.0\nelement vertex 1000000000\n" +
                        repeat("property float p\n", 4000) +
                        "property float x\nproperty float y\nproperty float z\nend_header\n";
  check_file(dir + "/claimed.ply", claimed + repeat("1 ", 4003) + "\n", "unexpected end of file");
  check_file(dir + "/binary.ply",
             "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000000000\nproperty double "
             "x\nproperty double y\nproperty double z\nend_header\n",
             "claims");
  check_file(dir + "/element.ply",
             "ply\nformat binary_little_endian 1.0\nelement junk 1000000000000000000\n" +
                 repeat("property double d\n", 4000) +
                 "element vertex 0\nproperty double x\nproperty double y\nproperty double z\nend_header\n",
             "too short");
  check_file(dir + "/magic.ply",
             "ply \r\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float "
             "z\nend_header\n1 2 3\n");
}

TEST_CASE("hostile text clouds: many columns, long lines") {
  const auto dir = test::temp_dir("hostile_text");
  for (const std::size_t columns : {4000, 20000, 400000}) {
    std::string header, row;
    for (std::size_t k = 0; k < columns; ++k) {
      header += (k ? "," : "") + std::string("c") + std::to_string(k);
      row += (k ? ",1" : "1");
    }
    check_file(dir + "/" + std::to_string(columns) + ".csv", header + "\n" + row + "\n",
               columns > 4096 ? "limit" : "");
  }
  check_file(dir + "/long.xyz", std::string(3 << 20, '1'), "longer than the limit");
}

TEST_CASE("hostile LAS: VLRs past the point data, absurd counts") {
  const auto dir = test::temp_dir("hostile_las");
  check_file(dir + "/count.las", las_header(0xffffffffu, 227 + 54) + std::string(54, '\0'),
             "VLR 1 of 4294967295");
  std::string vlr(54, '\0');
  const std::uint16_t length = 60000;
  std::memcpy(vlr.data() + 20, &length, 2);
  check_file(dir + "/length.las", las_header(1, 227 + 54) + vlr, "run past the offset to point data");
  std::string points = las_header(0, 227);
  const std::uint32_t count = 0xffffffffu;
  std::memcpy(points.data() + 107, &count, 4);
  check_file(dir + "/points.las", points, "claims");
}

namespace {

// A small LAS 1.4 point format 6 cloud written as LAZ (one layered chunk): its bytes, and where
// its chunk starts.
std::pair<std::string, std::size_t> layered_laz(const std::string& dir) {
  Cloud c;
  for (const auto& [name, type] : io::las_fields(6)) c.add_attribute(name, type);
  c.resize(200);
  for (std::size_t i = 0; i < c.size(); ++i) {
    c.x[i] = 0.01 * static_cast<double>(i);
    c.y[i] = 0.02 * static_cast<double>(i % 17);
    c.z[i] = 0.5 + 0.001 * static_cast<double>(i % 5);
    c.find("intensity")->set(i, static_cast<double>(i % 300));
  }
  const double scale[3] = {0.001, 0.001, 0.001}, offset[3] = {0, 0, 0};
  io::write_cloud(dir + "/layered.laz", c, io::Layout{io::las_layout(4, 6, 0, scale, offset)});
  const std::string laz = test::read_bytes(dir + "/layered.laz");
  std::uint32_t point_offset;
  std::memcpy(&point_offset, laz.data() + 96, 4);
  return {laz, point_offset + 8};
}

}  // namespace

TEST_CASE("hostile LAZ: each layer byte count that runs past its chunk, and every reproducer, refused") {
  const auto dir = test::temp_dir("hostile_laz");
  const auto [laz, chunk] = layered_laz(dir);
  check_file(dir + "/good.laz", laz);
  // POINT14's 9 layers' byte counts follow its 30-byte first record and the point count.
  for (std::size_t layer = 0; layer < 9; ++layer) {
    CAPTURE(layer);
    for (const std::uint32_t count : {0xFFFFFFFFu, 0x00100000u}) {
      std::string bad = laz;
      std::memcpy(bad.data() + chunk + 34 + 4 * layer, &count, 4);
      check_file(dir + "/layer.laz", bad, "run past the chunk");
    }
  }
  // The reproducers the fuzzing campaigns found, from the repository and from ../shared: each is
  // refused as damaged, except those named "-reads", whose streams are whole and decode (a GPS time
  // whose differences wrap past 64 bits, as LASzip's arithmetic does) without undefined behaviour.
  std::vector<std::filesystem::path> files;
  for (const auto& root : {std::filesystem::path(LSPROJ_SOURCE_DIR) / "tests/fuzz/regressions/laz",
                           std::filesystem::path(LSPROJ_SOURCE_DIR) / "../shared/data/hostile"})
    if (std::filesystem::is_directory(root))
      for (const auto& entry : std::filesystem::directory_iterator(root))
        if (entry.path().extension() == ".laz") files.push_back(entry.path());
  CHECK(files.size() >= 2);
  for (const auto& f : files) {
    const Outcome o = run_reader(f.string());
    INFO(f.string() << ": " << o.message);
    if (f.stem().string().ends_with("-reads")) {
      CHECK(o.status == 0);
      continue;
    }
    CHECK(o.status == 3);
    CHECK(o.message.find("is damaged") != std::string::npos);
  }
}

TEST_CASE("hostile PNG: an ancillary chunk that claims 1.3 GB costs no memory") {
  const auto dir = test::temp_dir("hostile_png_chunk");
  const std::string ihdr = std::string("\0\0\0\1\0\0\0\1\x08\0\0\0\0", 13);
  for (const char* type : {"zTXt", "iCCP", "tEXt", "iTXt", "sPLT", "prVt"}) {
    CAPTURE(std::string(type));
    std::string chunk = png_chunk(type, "k\0\0x");
    const std::uint32_t claimed = 1300000000u;  // big-endian length
    for (int b = 0; b < 4; ++b) chunk[b] = static_cast<char>(claimed >> (24 - 8 * b));
    const std::string png = std::string("\x89PNG\r\n\x1a\n", 8) + png_chunk("IHDR", ihdr) + chunk;
    check_file(dir + "/claims.png", png, "truncated");
  }
}

TEST_CASE("unbounded devices and FIFOs: /dev/zero under every extension, lying headers through a FIFO") {
  const auto dir = test::temp_dir("hostile_devices");
  for (const char* ext : {".pgm", ".png", ".json", ".txt", ".ply", ".xyz", ".csv", ".las"}) {
    const std::string link = dir + "/zero" + ext;
    REQUIRE(::symlink("/dev/zero", link.c_str()) == 0);
    check_bounded(link, 0);
  }
  const std::string fifo = dir + "/lies.ply";
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  const std::string lie =
      "ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list uint uint vertex_indices\n"
      "element vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n" +
      std::string("\xff\xff\xff\x7f", 4) + std::string(100, '\0');
  const auto feed = [&] {
    const int fd = ::open(fifo.c_str(), O_WRONLY);
    if (fd < 0) return;
    if (::write(fd, lie.data(), lie.size()) < 0) {}
    ::close(fd);
  };
  Outcome o = run_reader(fifo, feed);
  INFO(o.message);
  CHECK(o.status == 3);
  if (kMeasureMemory) CHECK(o.peak_kb <= baseline_kb() + 48 * 1024);
  // A good file through a FIFO reads.
  const std::string good = dir + "/good.xyz";
  REQUIRE(::mkfifo(good.c_str(), 0600) == 0);
  o = run_reader(good, [&] {
    const int fd = ::open(good.c_str(), O_WRONLY);
    const std::string text = "1 2 3\n4 5 6\n";
    if (fd >= 0 && ::write(fd, text.data(), text.size()) < 0) {}
    if (fd >= 0) ::close(fd);
  });
  CHECK(o.status == 0);
  // So does a LAS file (read without seeking), VLR and all.
  const Cloud c = test::make_cloud({{1, 2, 3}, {4, 5, 6}});
  io::write_cloud(dir + "/regular.las", c, io::Layout{});
  const std::string las = test::read_bytes(dir + "/regular.las"), las_fifo = dir + "/piped.las";
  REQUIRE(::mkfifo(las_fifo.c_str(), 0600) == 0);
  o = run_reader(las_fifo, [&] {
    const int fd = ::open(las_fifo.c_str(), O_WRONLY);
    if (fd >= 0 && ::write(fd, las.data(), las.size()) < 0) {}
    if (fd >= 0) ::close(fd);
  });
  INFO(o.message);
  CHECK(o.status == 0);
}

TEST_CASE("every input a fuzzer ever failed on reads or is refused, in bounded memory") {
  const std::filesystem::path root = std::filesystem::path(LSPROJ_SOURCE_DIR) / "tests/fuzz/regressions";
  REQUIRE(std::filesystem::is_directory(root));
  int files = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(root)) {
    if (!entry.is_regular_file()) continue;
    check_bounded(entry.path().string(), entry.file_size());
    ++files;
  }
  CHECK(files > 0);
}
