// LAZ against PDAL's reference files: every .laz written by LASzip and libLAS (LAS 1.2 point format
// 3, one with padding before the points) decodes to exactly the records of the .las it came from,
// and thin reads it as it reads the .las; PDAL's COPC file (LAS 1.4 format 7, layered chunks) holds
// the records of its .las, and lsproj re-encodes its chunks to their very bytes; malformed LAZ is
// InputError, never a crash; LAZ written by lsproj (formats 0-10, several chunks and scanner
// channels) reads back, by lsproj and by laz-perf (npm, for the formats it has: 0-3 and 6-8), to the
// records written; the version 1 items of old LASzip are refused with a message.
#include "io/format.hpp"
#include "io/las.hpp"
#include "io/laz/codec.hpp"
#include "io/laz/laz.hpp"
#include "support.hpp"

#include <lsproj/errors.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <random>

using namespace lsproj;
using namespace lsproj::io;
using lsproj::test::read_bytes;
using lsproj::test::run_cli;
using lsproj::test::temp_dir;
using lsproj::test::write_bytes;

namespace {

const std::string kPdal = test::pdal_dir();

// The point records of a LAS file (from its header's offset, count and record length; LAS 1.4's
// 64-bit count where the legacy one is 0).
std::string records_of(const std::string& las) {
  std::uint32_t offset, legacy;
  std::uint64_t count = 0;
  std::uint16_t length;
  std::memcpy(&offset, las.data() + 96, 4);
  std::memcpy(&length, las.data() + 105, 2);
  std::memcpy(&legacy, las.data() + 107, 4);
  count = legacy;
  if (count == 0 && las[25] >= 4) std::memcpy(&count, las.data() + 247, 8);
  return las.substr(offset, static_cast<std::size_t>(count) * length);
}

// laz-perf (scripts/decoders.sh), the independent LAZ decoder the "laz-perf" case compares with.
bool laz_perf_installed() {
  return test::exists(test::decoder_modules() + "/laz-perf/package.json");
}
// laz-perf's decoding of a LAZ file (tests/decoders/laz-perf.cjs): its records.
std::string laz_perf_records(const std::string& laz) {
  const std::string out = laz + ".laz-perf";
  const std::string cmd = "NODE_PATH=" + test::decoder_modules() + " node " + std::string(LSPROJ_SOURCE_DIR) +
                          "/tests/decoders/laz-perf.cjs " + laz + " " + out + " > /dev/null";
  if (std::system(cmd.c_str()) != 0) return "laz-perf failed";
  return read_bytes(out);
}

bool corpus_here() {
  return test::available(test::exists(kPdal + "/simple.laz"), "the PDAL corpus at " + kPdal);
}

// The corpus's LAS and LAZ files lsproj reads (all but two: LASzip's version 1 items, and a header
// that claims 1065 points with none behind it, which are refused).
const std::vector<std::string> kUnreadable = {"simple-laszip-compressor-version-1.2r0.laz",
                                              "1.2-no-points.las"};
std::vector<std::filesystem::path> corpus_files(bool readable) {
  std::vector<std::filesystem::path> files;
  for (const auto& sub : {std::string(), std::string("/permutations")})
    for (const auto& entry : std::filesystem::directory_iterator(kPdal + sub)) {
      const auto ext = entry.path().extension();
      const bool listed =
          std::find(kUnreadable.begin(), kUnreadable.end(), entry.path().filename()) != kUnreadable.end();
      if ((ext == ".las" || ext == ".laz") && listed != readable) files.push_back(entry.path());
    }
  std::sort(files.begin(), files.end());
  return files;
}

// A cloud of point format `format` with `extra` extra bytes, n points in runs and jumps every
// field's coder has a case for, written as LAS (and as LAZ by translate, in chunks of 7,777
// points): the two paths.
std::pair<std::string, std::string> format_files(const std::string& dir, std::uint8_t format,
                                                 std::uint16_t extra, std::size_t n) {
  Cloud c;
  for (const auto& [name, type] : las_fields(format)) c.add_attribute(name, type);
  for (std::uint16_t b = 0; b < extra; ++b)
    c.add_attribute("extra_byte_" + std::to_string(b), ScalarType::u8);
  c.resize(n);
  std::mt19937 rng(format * 10 + extra);
  for (std::size_t i = 0; i < n; ++i) {
    c.x[i] = 100.0 + 0.01 * static_cast<double>(i % 997) + 0.001 * static_cast<double>(rng() % 50);
    c.y[i] = 200.0 + 0.02 * static_cast<double>(i / 997);
    c.z[i] = 10.0 + 0.001 * static_cast<double>(rng() % 3000);
    for (auto& a : c.attributes) {
      const std::string& name = a.name();
      if (name == "gps_time")  // steady, with jumps past 32 bits and back
        a.set(i, 1.0e5 + 1e-4 * static_cast<double>(i) + (i % 5000 < 10 ? 1.0e9 : 0.0));
      else if (name == "return_number" || name == "number_of_returns")
        a.set(i, static_cast<double>(1 + (i + rng() % 2) % (format >= 6 ? 15 : 5)));
      else if (name == "red" || name == "green" || name == "blue" || name == "nir")
        a.set(i, static_cast<double>((i * 37 + (name == "red" ? 0 : rng() % 300)) % 65536));
      else if (name == "scanner_channel")  // runs on one channel, some switching at every point
        a.set(i, static_cast<double>(i % 20000 < 500 ? rng() % 4 : (i / 7000) % 4));
      else if (name == "wave_byte_offset")  // mostly the packet after the last, some far
        a.set(i, static_cast<double>(i % 900 == 0 ? (std::uint64_t{1} << 40) + i : 4096 * i));
      else if (name == "wave_packet_size")
        a.set(i, i % 300 == 0 ? 2048.0 : 4096.0);
      else if (name == "scan_angle" && format >= 6)
        a.set(i, static_cast<double>(static_cast<int>(rng() % 60000) - 30000));
      else if (rng() % 4 == 0)
        a.set(i, static_cast<double>(rng() % 256));
    }
  }
  const double scale[3] = {0.001, 0.001, 0.001}, offset[3] = {100, 200, 0};
  const std::string stem = dir + "/p" + std::to_string(format) + "-" + std::to_string(extra);
  const std::string las = stem + ".las", laz = stem + ".laz";
  const std::uint8_t minor = format >= 6 ? 4 : format >= 4 ? 3 : 2;
  write_cloud(las, c, Layout{las_layout(minor, format, extra, scale, offset)});
  REQUIRE(run_cli({"translate", las, "-o", laz, "--quiet", "--chunk-size", "7777"}) == 0);
  return {las, laz};
}

}  // namespace

TEST_CASE("LAZ: LASzip's and libLAS's files decode to exactly the records of the LAS they came from") {
  if (!corpus_here()) return;
  const auto dir = temp_dir("laz_reference");
  const std::vector<std::pair<std::string, std::string>> pairs = {
      {"simple.laz", "simple.las"},
      {"laszip-generated.laz", "basefile.las"},
      {"liblas-generated.laz", "basefile.las"},
      {"laszip-generated_with2bytespadding.laz", "basefile.las"}};
  for (const auto& [laz, las] : pairs) {
    CAPTURE(laz);
    const auto a = read_cloud(kPdal + "/" + laz, 100), b = read_cloud(kPdal + "/" + las);
    REQUIRE(a.cloud.size() == b.cloud.size());
    REQUIRE(a.cloud.attributes.size() == b.cloud.attributes.size());
    for (std::size_t i = 0; i < a.cloud.size(); ++i) {
      REQUIRE(a.cloud.point(i) == b.cloud.point(i));
      for (std::size_t k = 0; k < a.cloud.attributes.size(); ++k)
        REQUIRE(a.cloud.attributes[k].get(i) == b.cloud.attributes[k].get(i));
    }
    // Written as LAS: the same record bytes, the LASzip VLR gone.
    write_cloud(dir + "/out.las", a.cloud, a.layout);
    const std::string out = read_bytes(dir + "/out.las");
    CHECK(records_of(out) == records_of(read_bytes(kPdal + "/" + las)));
    CHECK(out.find("laszip encoded") == std::string::npos);
    CHECK(static_cast<unsigned char>(out[104]) == 3);
  }
}

TEST_CASE("LAZ: thin in.laz writes the records thin in.las writes") {
  if (!corpus_here()) return;
  const auto dir = temp_dir("laz_thin");
  REQUIRE(run_cli({"thin", kPdal + "/simple.laz", "-o", dir + "/a.las", "--quiet"}) == 0);
  REQUIRE(run_cli({"thin", kPdal + "/simple.las", "-o", dir + "/b.las", "--quiet"}) == 0);
  CHECK(records_of(read_bytes(dir + "/a.las")) == records_of(read_bytes(dir + "/b.las")));
  // LAS 1.4 format 6 (layered LAZ) the same way.
  REQUIRE(run_cli({"thin", kPdal + "/test1_4.las", "-o", dir + "/c.laz", "--quiet"}) == 0);
  REQUIRE(run_cli({"thin", kPdal + "/test1_4.las", "-o", dir + "/c.las", "--quiet"}) == 0);
  REQUIRE(run_cli({"translate", dir + "/c.laz", "-o", dir + "/c2.las", "--quiet"}) == 0);
  CHECK(read_bytes(dir + "/c2.las") == read_bytes(dir + "/c.las"));
  CHECK(run_cli({"info", kPdal + "/simple-laszip-compressor-version-1.2r0.laz"}) == 3);  // version 1 items
}

TEST_CASE("LAZ: truncated, cut and corrupted files are InputError, never a crash") {
  if (!corpus_here()) return;
  const auto dir = temp_dir("laz_bad");
  // Per file, the flipped bytes that are refused: in simple.laz's one pointwise chunk each flip
  // throws the coder off its stream, which then runs past its end; the COPC file's 65 layered
  // chunks of about 16 points end before most flips show (those decode to other values, in full).
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"simple.laz",
       " 600 1597 2594 3591 4588 5585 6582 7579 8576 9573 10570 11567 12564 13561 14558 15555 16552 17549"},
      {"1.2-with-color.copc.laz", " 600 3591 4588 8576 13561 16552 18546 22534 28516 30510 31507"}};
  for (const auto& [name, refused_at] : cases) {
    CAPTURE(name);
    const std::string good = read_bytes(kPdal + "/" + name);
    const std::size_t points = read_cloud(kPdal + "/" + name).cloud.size();
    REQUIRE(points == 1065);
    const std::string path = dir + "/bad.laz";
    // 0: read with every point, 1: refused naming the file; anything else fails the case.
    const auto outcome = [&](const std::string& bytes) {
      write_bytes(path, bytes);
      try {
        const auto c = read_cloud(path);
        CHECK(c.cloud.size() == points);
        return 0;
      } catch (const InputError& e) {
        CHECK(std::string(e.what()).rfind(path, 0) == 0);
        return 1;
      }
    };
    for (std::size_t cut : {100, 400, 800, 1000, 5000, 12000, 18000}) {
      CAPTURE(cut);
      CHECK(outcome(good.substr(0, std::min(cut, good.size() - 1))) == 1);
    }
    std::string lying = good;  // the chunk table said to lie past the end
    const std::uint32_t offset = [&] {
      std::uint32_t o;
      std::memcpy(&o, good.data() + 96, 4);
      return o;
    }();
    const std::int64_t far = 1 << 30;
    std::memcpy(lying.data() + offset, &far, 8);
    CHECK(outcome(lying) == 1);
    std::string refused;
    for (std::size_t at = 600; at < good.size(); at += 997) {  // a byte flipped
      std::string b = good;
      b[at] = static_cast<char>(b[at] ^ 0x5A);
      if (outcome(b) == 1) refused += " " + std::to_string(at);
    }
    CHECK(refused == refused_at);
  }
}

TEST_CASE("LAZ codec: what the encoder writes, the decoder reads back: symbols, bits, raw bits, integers") {
  std::mt19937 rng(7);
  enum Op { kBit, kSymbol, kRaw, kInt32, kInt16 };
  struct Step {
    Op op;
    std::uint32_t a, b;  // bits or model; the value
    std::int32_t pred, real;
  };
  std::vector<Step> steps;
  const std::int32_t extremes[] = {0,     1,     -1, 2, INT32_MAX, INT32_MIN, INT32_MAX - 1, INT32_MIN + 1,
                                   65535, -65536};
  for (int i = 0; i < 200000; ++i) {
    const Op op = static_cast<Op>(rng() % 5);
    Step s{op, 0, 0, 0, 0};
    switch (op) {
      case kBit:
        s.b = (rng() % 10) < 8;  // skewed, so the model adapts
        break;
      case kSymbol:
        s.a = rng() % 3;  // model 2, 64 or 600 symbols
        s.b = static_cast<std::uint32_t>(std::min<double>(std::exponential_distribution<>(0.2)(rng), 1.0e9));
        s.b %= (s.a == 0 ? 2 : s.a == 1 ? 64 : 600);
        break;
      case kRaw:
        s.a = 1 + rng() % 32;
        s.b = s.a == 32 ? static_cast<std::uint32_t>(rng())
                        : static_cast<std::uint32_t>(rng()) & ((1u << s.a) - 1);
        break;
      case kInt32:
      case kInt16: {
        const bool wide = op == kInt32;
        s.a = rng() % 3;  // context
        s.pred = (rng() % 8 == 0) ? extremes[rng() % 10] : static_cast<std::int32_t>(rng() % 2000) - 1000;
        const std::int32_t step =
            (rng() % 8 == 0) ? extremes[rng() % 10] : static_cast<std::int32_t>(rng() % 64) - 32;
        s.real =
            static_cast<std::int32_t>(static_cast<std::uint32_t>(s.pred) + static_cast<std::uint32_t>(step));
        if (!wide) {
          s.pred &= 0xFFFF;
          s.real &= 0xFFFF;
        }
        break;
      }
    }
    steps.push_back(s);
  }
  using namespace lsproj::io::laz;
  const auto models = [] {
    return std::tuple<BitModel, std::vector<SymbolModel>, IntegerDecoder, IntegerDecoder>(
        BitModel{}, {SymbolModel(2), SymbolModel(64), SymbolModel(600)}, IntegerDecoder(32, 3),
        IntegerDecoder(16, 3));
  };
  auto [ebit, esym, e32, e16] = models();
  Encoder e;
  for (const Step& s : steps) {
    if (s.op == kBit) e.bit(ebit, s.b);
    if (s.op == kSymbol) e.symbol(esym[s.a], s.b);
    if (s.op == kRaw) e.raw_bits(s.a, s.b);
    if (s.op == kInt32) e32.encode(e, s.pred, s.real, s.a);
    if (s.op == kInt16) e16.encode(e, s.pred, s.real, s.a);
  }
  const std::vector<std::uint8_t> bytes = e.finish();
  auto [dbit, dsym, d32, d16] = models();
  Decoder d(bytes.data(), bytes.size());
  std::size_t wrong = 0;
  for (const Step& s : steps) {
    std::uint32_t got = 0, want = s.b;
    if (s.op == kBit) got = d.bit(dbit);
    if (s.op == kSymbol) got = d.symbol(dsym[s.a]);
    if (s.op == kRaw) got = d.raw_bits(s.a);
    if (s.op == kInt32)
      got = static_cast<std::uint32_t>(d32.decode(d, s.pred, s.a)), want = static_cast<std::uint32_t>(s.real);
    if (s.op == kInt16)
      got = static_cast<std::uint32_t>(d16.decode(d, s.pred, s.a)), want = static_cast<std::uint32_t>(s.real);
    wrong += got != want;
  }
  CHECK(wrong == 0);
  CHECK(d.position() == bytes.size());  // the decoder reads exactly the stream: readers stay in step
  CHECK(bytes.size() < 200000 * 3);     // it compresses (the skewed bits and symbols)
}

TEST_CASE("LAZ chunks: PDAL's records encoded then decoded come back, about as small as LASzip's") {
  if (!corpus_here()) return;
  using namespace lsproj::io::laz;
  const std::string las = read_bytes(kPdal + "/simple.las"), records = records_of(las);
  constexpr std::size_t kRecord = 34, kPoints = 1065;
  REQUIRE(records.size() == kRecord * kPoints);
  Vlr vlr;
  vlr.compressor = 2;
  vlr.chunk_size = 50000;
  vlr.items = {{kPoint10, 20, 2}, {kGpsTime11, 8, 2}, {kRgb12, 6, 2}};
  for (std::size_t chunk : {std::size_t{1}, std::size_t{7}, std::size_t{500}, kPoints}) {
    CAPTURE(chunk);
    std::string decoded, coded;
    std::size_t coded_bytes = 0;
    for (std::size_t first = 0; first < kPoints; first += chunk) {
      const std::size_t n = std::min(chunk, kPoints - first);
      ChunkWriter w(vlr);
      for (std::size_t r = first; r < first + n; ++r)
        w.write(reinterpret_cast<const std::uint8_t*>(records.data()) + r * kRecord);
      std::vector<std::uint8_t> bytes = w.finish();
      coded_bytes += bytes.size();
      coded.append(bytes.begin(), bytes.end());
      ChunkReader reader(vlr, std::move(bytes));
      std::string out(n * kRecord, '\0');
      reader.read(n, reinterpret_cast<std::uint8_t*>(out.data()));
      decoded += out;
    }
    CHECK(decoded == records);
    if (chunk == kPoints) {
      // LASzip's own file of these records: its one chunk is the point data less the table.
      const std::string laz = read_bytes(kPdal + "/simple.laz");
      std::uint32_t offset;
      std::memcpy(&offset, laz.data() + 96, 4);
      std::int64_t table;
      std::memcpy(&table, laz.data() + offset, 8);
      const double reference = static_cast<double>(table - offset - 8);
      MESSAGE("one chunk of 1065 records: " << coded_bytes << " bytes, LASzip's " << reference);
      CHECK(std::abs(static_cast<double>(coded_bytes) - reference) <= 0.02 * reference);
      CHECK(coded == laz.substr(offset + 8, static_cast<std::size_t>(reference)));  // LASzip's very bytes
    }
  }
  // The chunk table round trip, fixed and variable.
  const std::vector<Chunk> chunks = {{50000, 123456}, {50000, 99999}, {17, 40}, {3, 5000000}};
  for (bool variable : {false, true}) {
    const auto bytes = encode_chunk_table(chunks, variable);
    const auto back = decode_chunk_table(bytes.data(), bytes.size(), 4, variable);
    for (std::size_t c = 0; c < 4; ++c) {
      CHECK(back[c].bytes == chunks[c].bytes);
      if (variable) CHECK(back[c].points == chunks[c].points);
    }
  }
}

TEST_CASE("LAZ writing: LAS to LAZ to LAS gives the LAS back byte for byte, with LASzip's chunk bytes") {
  if (!corpus_here()) return;
  const auto dir = temp_dir("laz_write_simple");
  REQUIRE(run_cli({"translate", kPdal + "/simple.las", "-o", dir + "/a.laz", "--quiet"}) == 0);
  REQUIRE(run_cli({"translate", dir + "/a.laz", "-o", dir + "/b.las", "--quiet"}) == 0);
  CHECK(read_bytes(dir + "/b.las") == read_bytes(kPdal + "/simple.las"));
  // The same points as LASzip wrote them into simple.laz: the same chunk, the same file size.
  const std::string ours = read_bytes(dir + "/a.laz"), theirs = read_bytes(kPdal + "/simple.laz");
  const auto chunk = [](const std::string& laz) {
    std::uint32_t offset;
    std::int64_t table;
    std::memcpy(&offset, laz.data() + 96, 4);
    std::memcpy(&table, laz.data() + offset, 8);
    return laz.substr(offset + 8, static_cast<std::size_t>(table) - offset - 8);
  };
  CHECK(chunk(ours) == chunk(theirs));
  CHECK(ours.size() == theirs.size());
  // thin in.laz -o out.laz: the records thin writes as LAS.
  REQUIRE(run_cli({"thin", dir + "/a.laz", "-o", dir + "/t.laz", "--quiet"}) == 0);
  REQUIRE(run_cli({"thin", kPdal + "/simple.las", "-o", dir + "/t.las", "--quiet"}) == 0);
  REQUIRE(run_cli({"translate", dir + "/t.laz", "-o", dir + "/t2.las", "--quiet"}) == 0);
  CHECK(records_of(read_bytes(dir + "/t2.las")) == records_of(read_bytes(dir + "/t.las")));
}

TEST_CASE("LAZ writing: every reference LAS and LAZ file thinned or translated to LAZ reads back whole") {
  if (!corpus_here()) return;
  const auto dir = temp_dir("laz_write_corpus");
  for (const auto& path : corpus_files(false)) CHECK(run_cli({"info", path.string()}) == 3);
  const auto files = corpus_files(true);
  CHECK(files.size() == 19);
  for (const auto& path : files) {
    const std::string in = path.string();
    CAPTURE(in);
    const auto source = read_cloud(in);
    // translate: the LAZ holds the records of the LAS written with the same options.
    REQUIRE(run_cli({"translate", in, "-o", dir + "/t.laz", "--quiet"}) == 0);
    REQUIRE(run_cli({"translate", in, "-o", dir + "/t.las", "--quiet"}) == 0);
    CHECK(read_cloud(dir + "/t.laz").cloud.size() == source.cloud.size());
    REQUIRE(run_cli({"translate", dir + "/t.laz", "-o", dir + "/t2.las", "--quiet"}) == 0);
    CHECK(records_of(read_bytes(dir + "/t2.las")) == records_of(read_bytes(dir + "/t.las")));
    // thin: every point back.
    REQUIRE(run_cli({"thin", in, "-o", dir + "/thin.laz", "--quiet"}) == 0);
    CHECK(read_cloud(dir + "/thin.laz").cloud.size() == source.cloud.size());
  }
}

TEST_CASE(
    "LAZ writing: formats 0-10 with and without extra bytes, several chunks and scanner channels: lsproj "
    "reads back the records") {
  const auto dir = temp_dir("laz_write_formats");
  for (std::uint8_t format = 0; format <= 10; ++format) {
    for (std::uint16_t extra : {std::uint16_t{0}, std::uint16_t{3}}) {
      CAPTURE(int{format});
      CAPTURE(extra);
      const auto [las, laz] = format_files(dir, format, extra, 120000);  // three chunks of 50,000
      REQUIRE(run_cli({"translate", laz, "-o", dir + "/back.las", "--quiet"}) == 0);
      CHECK(read_bytes(dir + "/back.las") == read_bytes(las));
      MESSAGE("format " << int{format} << " + " << extra << " bytes: LAZ " << read_bytes(laz).size()
                        << " bytes, LAS " << read_bytes(las).size());
      CHECK(read_bytes(laz).size() < read_bytes(las).size());
    }
  }
}

TEST_CASE(
    "laz-perf decodes what lsproj writes to the records lsproj wrote: the reference files translated "
    "and thinned, formats 0-3 and 6-8") {
  if (!test::available(laz_perf_installed(), "laz-perf, the independent LAZ decoder (scripts/decoders.sh)"))
    return;
  if (!corpus_here()) return;
  const auto dir = temp_dir("laz_perf");
  std::size_t compared = 0;
  for (const auto& path : corpus_files(true)) {
    CAPTURE(path.string());
    REQUIRE(run_cli({"translate", path.string(), "-o", dir + "/t.laz", "--quiet"}) == 0);
    REQUIRE(run_cli({"translate", path.string(), "-o", dir + "/t.las", "--quiet"}) == 0);
    CHECK(laz_perf_records(dir + "/t.laz") == records_of(read_bytes(dir + "/t.las")));
    ++compared;
  }
  REQUIRE(run_cli({"thin", kPdal + "/test1_4.las", "-o", dir + "/c.laz", "--quiet"}) == 0);  // layered
  REQUIRE(run_cli({"thin", kPdal + "/test1_4.las", "-o", dir + "/c.las", "--quiet"}) == 0);
  CHECK(laz_perf_records(dir + "/c.laz") == records_of(read_bytes(dir + "/c.las")));
  // laz-perf decodes formats 0-3 and 6-8 (it has no wave packets).
  for (const std::uint8_t format : {0, 1, 2, 3, 6, 7, 8}) {
    for (std::uint16_t extra : {std::uint16_t{0}, std::uint16_t{3}}) {
      CAPTURE(int{format});
      CAPTURE(extra);
      const auto [las, laz] = format_files(dir, format, extra, 120000);
      CHECK(laz_perf_records(laz) == records_of(read_bytes(las)));
      ++compared;
    }
  }
  CHECK(compared == 19 + 14);
}

TEST_CASE(
    "LAZ 1.4: PDAL's COPC file (format 7, 65 variable chunks) decodes to the records of its .las, "
    "and its chunks re-encode to their own bytes") {
  if (!corpus_here()) return;
  using namespace lsproj::io::laz;
  const std::string copc = read_bytes(kPdal + "/1.2-with-color.copc.laz");
  // The same points as 1.2-with-color.las (format 3), in the octree's order: compared field by field
  // as sorted rows.
  const auto a = read_cloud(kPdal + "/1.2-with-color.copc.laz"),
             b = read_cloud(kPdal + "/1.2-with-color.las");
  REQUIRE(a.cloud.size() == b.cloud.size());
  const std::vector<std::string> shared = {"intensity",
                                           "return_number",
                                           "number_of_returns",
                                           "classification",
                                           "user_data",
                                           "point_source_id",
                                           "gps_time",
                                           "red",
                                           "green",
                                           "blue"};
  const auto rows = [&](const Cloud& c) {
    std::vector<std::vector<double>> r(c.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
      const Vec3 p = c.point(i);
      r[i] = {std::round(p.x() * 100), std::round(p.y() * 100), std::round(p.z() * 100)};
      for (const auto& name : shared) r[i].push_back(c.find(name)->get(i));
    }
    std::sort(r.begin(), r.end());
    return r;
  };
  CHECK(rows(a.cloud) == rows(b.cloud));
  // Its chunks: each decoded, then encoded again by lsproj.
  const auto u32 = [&](std::size_t at) {
    std::uint32_t v;
    std::memcpy(&v, copc.data() + at, 4);
    return v;
  };
  const auto u16 = [&](std::size_t at) {
    std::uint16_t v;
    std::memcpy(&v, copc.data() + at, 2);
    return v;
  };
  std::optional<Vlr> vlr;
  for (std::size_t at = u16(94), i = 0; i < u32(100); ++i, at += 54 + u16(at + 20))
    if (copc.compare(at + 2, 14, "laszip encoded") == 0)
      vlr = parse_vlr(reinterpret_cast<const std::uint8_t*>(copc.data()) + at + 54, u16(at + 20), "copc", at);
  REQUIRE(vlr);
  CHECK(vlr->compressor == kLayered);
  CHECK(vlr->variable_chunks());
  const std::size_t points_at = u32(96), record = 36;
  std::int64_t table;
  std::memcpy(&table, copc.data() + points_at, 8);
  const std::uint32_t count = u32(static_cast<std::size_t>(table) + 4);
  const auto* coded = reinterpret_cast<const std::uint8_t*>(copc.data()) + table + 8;
  const auto chunks =
      decode_chunk_table(coded, copc.size() - static_cast<std::size_t>(table) - 8, count, true);
  REQUIRE(chunks.size() == 65);
  std::size_t at = points_at + 8, theirs = 0, ours = 0, same = 0, points = 0;
  for (const Chunk& c : chunks) {
    const std::vector<std::uint8_t> bytes(copc.begin() + static_cast<std::ptrdiff_t>(at),
                                          copc.begin() + static_cast<std::ptrdiff_t>(at + c.bytes));
    at += c.bytes;
    std::vector<std::uint8_t> records(c.points * record);
    ChunkReader(*vlr, bytes).read(c.points, records.data());
    ChunkWriter w(*vlr);
    for (std::size_t r = 0; r < c.points; ++r) w.write(records.data() + r * record);
    const std::vector<std::uint8_t> again = w.finish();
    std::vector<std::uint8_t> back(c.points * record);
    ChunkReader(*vlr, again).read(c.points, back.data());
    REQUIRE(back == records);
    theirs += bytes.size();
    ours += again.size();
    same += again == bytes;
    points += c.points;
  }
  CHECK(points == 1065);
  MESSAGE("COPC chunks: " << theirs << " bytes; lsproj's encoding of the same records and chunks: " << ours
                          << " bytes, " << same << " of 65 chunks byte for byte");
  CHECK(same == 65);
  CHECK(ours == theirs);
}
