#include "io/las.hpp"

#include <lsproj/errors.hpp>
#include "io/atomic_file.hpp"
#include "io/byte_reader.hpp"
#include "io/laz/codec.hpp"
#include "io/laz/laz.hpp"
#include "io/scaled.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace lsproj::io {

namespace {

// One per-point field: where it sits in the record, and for bit fields which bits.
struct Field {
  const char* name;
  ScalarType type;
  std::uint16_t offset;
  std::uint8_t bit_shift = 0;
  std::uint8_t bit_count = 0;  // 0: the whole value
};

constexpr std::array<std::uint16_t, 11> kRecordSize = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};

void add_wave(std::vector<Field>& f, std::uint16_t at) {
  f.push_back({"wave_packet_descriptor_index", ScalarType::u8, at});
  f.push_back({"wave_byte_offset", ScalarType::u64, static_cast<std::uint16_t>(at + 1)});
  f.push_back({"wave_packet_size", ScalarType::u32, static_cast<std::uint16_t>(at + 9)});
  f.push_back({"wave_return_location", ScalarType::f32, static_cast<std::uint16_t>(at + 13)});
  f.push_back({"wave_xt", ScalarType::f32, static_cast<std::uint16_t>(at + 17)});
  f.push_back({"wave_yt", ScalarType::f32, static_cast<std::uint16_t>(at + 21)});
  f.push_back({"wave_zt", ScalarType::f32, static_cast<std::uint16_t>(at + 25)});
}

void add_rgb(std::vector<Field>& f, std::uint16_t at) {
  f.push_back({"red", ScalarType::u16, at});
  f.push_back({"green", ScalarType::u16, static_cast<std::uint16_t>(at + 2)});
  f.push_back({"blue", ScalarType::u16, static_cast<std::uint16_t>(at + 4)});
}

// The fields after X, Y, Z (bytes 0-11) of each point format, per the LAS 1.4 R15 tables.
std::vector<Field> fields_of(std::uint8_t format) {
  std::vector<Field> f;
  f.push_back({"intensity", ScalarType::u16, 12});
  if (format <= 5) {
    f.push_back({"return_number", ScalarType::u8, 14, 0, 3});
    f.push_back({"number_of_returns", ScalarType::u8, 14, 3, 3});
    f.push_back({"scan_direction_flag", ScalarType::u8, 14, 6, 1});
    f.push_back({"edge_of_flight_line", ScalarType::u8, 14, 7, 1});
    f.push_back({"classification", ScalarType::u8, 15, 0, 5});
    f.push_back({"synthetic", ScalarType::u8, 15, 5, 1});
    f.push_back({"key_point", ScalarType::u8, 15, 6, 1});
    f.push_back({"withheld", ScalarType::u8, 15, 7, 1});
    f.push_back({"scan_angle_rank", ScalarType::i8, 16});
    f.push_back({"user_data", ScalarType::u8, 17});
    f.push_back({"point_source_id", ScalarType::u16, 18});
    if (format == 1 || format >= 3) f.push_back({"gps_time", ScalarType::f64, 20});
    if (format == 2) add_rgb(f, 20);
    if (format == 3 || format == 5) add_rgb(f, 28);
    if (format == 4) add_wave(f, 28);
    if (format == 5) add_wave(f, 34);
    return f;
  }
  f.push_back({"return_number", ScalarType::u8, 14, 0, 4});
  f.push_back({"number_of_returns", ScalarType::u8, 14, 4, 4});
  f.push_back({"synthetic", ScalarType::u8, 15, 0, 1});
  f.push_back({"key_point", ScalarType::u8, 15, 1, 1});
  f.push_back({"withheld", ScalarType::u8, 15, 2, 1});
  f.push_back({"overlap", ScalarType::u8, 15, 3, 1});
  f.push_back({"scanner_channel", ScalarType::u8, 15, 4, 2});
  f.push_back({"scan_direction_flag", ScalarType::u8, 15, 6, 1});
  f.push_back({"edge_of_flight_line", ScalarType::u8, 15, 7, 1});
  f.push_back({"classification", ScalarType::u8, 16});
  f.push_back({"user_data", ScalarType::u8, 17});
  f.push_back({"scan_angle", ScalarType::i16, 18});
  f.push_back({"point_source_id", ScalarType::u16, 20});
  f.push_back({"gps_time", ScalarType::f64, 22});
  if (format == 7 || format == 8 || format == 10) add_rgb(f, 30);
  if (format == 8 || format == 10) f.push_back({"nir", ScalarType::u16, 36});
  if (format == 9) add_wave(f, 30);
  if (format == 10) add_wave(f, 38);
  return f;
}

// Header offsets (LAS 1.4 R15, Table 3).
constexpr std::size_t kVersionMinor = 25, kHeaderSize = 94, kPointOffset = 96, kFormat = 104,
                      kRecordLength = 105, kLegacyCount = 107, kLegacyByReturn = 111, kScale = 131,
                      kOffset = 155, kMaxX = 179, kWaveformStart = 227, kEvlrStart = 235, kEvlrCount = 243,
                      kCount = 247, kByReturn = 255, kVlrCount = 100, kMinHeader = 227, kVlrHeader = 54,
                      kEvlrHeader = 60;

template <class T>
T get(const std::vector<std::uint8_t>& b, std::size_t at) {
  return load<T>(b.data() + at, false);
}
template <class T>
void put(std::vector<std::uint8_t>& b, std::size_t at, T v) {
  store<T>(b.data() + at, v, false);
}

std::string byte_pos(std::uint64_t at) {
  return "byte " + std::to_string(at);
}

// Where the VLRs of a header (checked by the reader, or made by las_layout) end.
std::size_t end_of_vlrs(const std::vector<std::uint8_t>& h) {
  std::size_t at = get<std::uint16_t>(h, kHeaderSize);
  for (std::uint32_t i = 0, n = get<std::uint32_t>(h, kVlrCount); i < n; ++i)
    at += kVlrHeader + get<std::uint16_t>(h, at + 20);
  return at;
}

// Points a LAZ chunk may claim per byte of its data: real scans take some bytes a point, only
// exact repetitions compress below a byte; the limit keeps a lying header or chunk table from
// making a small file decode for hours.
constexpr std::uint64_t kMaxLazPointsPerByte = 1024;

// Reads of a regular file at given offsets (a LAZ file's chunk table and EVLRs follow its chunks).
class RandomAccess {
 public:
  explicit RandomAccess(const std::string& path) : path_(path), f_(std::fopen(path.c_str(), "rb")) {
    if (!f_) throw InputError(path, "", std::string("cannot open: ") + std::strerror(errno));
    if (::fseeko(f_, 0, SEEK_END) != 0) throw InputError(path, "", "cannot seek");
    size_ = static_cast<std::uint64_t>(::ftello(f_));
  }
  ~RandomAccess() { std::fclose(f_); }
  RandomAccess(const RandomAccess&) = delete;
  RandomAccess& operator=(const RandomAccess&) = delete;
  std::uint64_t size() const { return size_; }
  void read(std::uint64_t at, void* dst, std::size_t n, const char* what) {
    if (at > size_ || n > size_ - at || ::fseeko(f_, static_cast<off_t>(at), SEEK_SET) != 0 ||
        std::fread(dst, 1, n, f_) != n)
      throw InputError(path_, byte_pos(at), std::string("unexpected end of file while reading ") + what);
  }
  std::uint64_t read_u64(std::uint64_t at, const char* what) {
    std::uint8_t b[8];
    read(at, b, 8, what);
    return load<std::uint64_t>(b, false);
  }

 private:
  std::string path_;
  std::FILE* f_;
  std::uint64_t size_ = 0;
};

class LasSource final : public ChunkSource {
 public:
  explicit LasSource(const std::string& path) : in_(path) {
    const std::string& file = in_.path();
    if (in_.remaining() < kMinHeader)
      throw InputError(file, "header",
                       "too short for a LAS header (" + std::to_string(in_.remaining()) + " bytes)");
    std::vector<std::uint8_t> h(kMinHeader);
    in_.read_exact(h.data(), h.size(), "LAS header");
    if (std::memcmp(h.data(), "LASF", 4) != 0)
      throw InputError(file, "byte 0", "not a LAS file (missing 'LASF' signature)");
    const int major = h[24], minor = h[kVersionMinor];
    if (major != 1 || minor > 4)
      throw InputError(file, "byte 24",
                       "unsupported LAS version " + std::to_string(major) + "." + std::to_string(minor) +
                           " (1.0-1.4 are)");
    const std::uint16_t header_size = get<std::uint16_t>(h, kHeaderSize);
    const std::uint32_t point_offset = get<std::uint32_t>(h, kPointOffset);
    const std::uint8_t raw_format = h[kFormat];
    const bool compressed = (raw_format & 0xC0) != 0;  // LASzip marks its point data so
    const std::uint8_t format = raw_format & 0x3F;
    if (format > 10)
      throw InputError(file, byte_pos(kFormat), "unknown point data format " + std::to_string(format));
    if (minor < 2 && format > 1)
      throw InputError(file, byte_pos(kFormat),
                       "point data format " + std::to_string(format) + " does not exist in LAS 1." +
                           std::to_string(minor) + " (0 and 1 do)");
    const std::uint16_t record_length = get<std::uint16_t>(h, kRecordLength);
    if (record_length < kRecordSize[format])
      throw InputError(file, byte_pos(kRecordLength),
                       "point record length " + std::to_string(record_length) + " is shorter than format " +
                           std::to_string(format) + "'s " + std::to_string(kRecordSize[format]) + " bytes");
    // Extra bytes past a format's fields become one attribute each (extra_byte_K).
    if (static_cast<std::size_t>(record_length - kRecordSize[format]) > kMaxAttributes)
      throw InputError(file, byte_pos(kRecordLength),
                       "point record length " + std::to_string(record_length) + " leaves " +
                           std::to_string(record_length - kRecordSize[format]) +
                           " extra bytes, more than the limit of " + std::to_string(kMaxAttributes) +
                           " (each is an attribute)");
    const std::size_t min_header = minor >= 4 ? 375 : minor == 3 ? 235 : 227;
    if (header_size < min_header || point_offset < header_size || point_offset - kMinHeader > in_.remaining())
      throw InputError(file, "header",
                       "inconsistent header size " + std::to_string(header_size) +
                           " / offset to point data " + std::to_string(point_offset));
    layout_.version_minor = static_cast<std::uint8_t>(minor);
    layout_.point_format = format;
    layout_.record_length = record_length;
    layout_.head = std::move(h);
    in_.read_append(layout_.head, point_offset - kMinHeader, "LAS header and VLRs");
    check_vlrs(header_size, point_offset);
    for (int a = 0; a < 3; ++a) {
      layout_.scale[a] = get<double>(layout_.head, kScale + 8 * a);
      layout_.offset[a] = get<double>(layout_.head, kOffset + 8 * a);
      if (!(std::isfinite(layout_.scale[a]) && layout_.scale[a] != 0.0 && std::isfinite(layout_.offset[a])))
        throw InputError(file, byte_pos(kScale + 8 * a), "scale or offset is zero or not finite");
    }
    count_ = get<std::uint32_t>(layout_.head, kLegacyCount);
    if (minor >= 4) {
      const auto count64 = get<std::uint64_t>(layout_.head, kCount);
      if (count64 != 0 || format >= 6) count_ = count64;
    }
    if (compressed) {
      laz_ = std::make_unique<LazPoints>(open_laz(header_size, point_offset));
    } else if (count_ > in_.remaining() / record_length)
      throw InputError(file, "header",
                       "header claims " + std::to_string(count_) + " points of " +
                           std::to_string(record_length) + " bytes but only " +
                           std::to_string(in_.remaining()) + " bytes follow the header");
    fields_ = fields_of(format);
    for (const auto& f : fields_) schema_.add_attribute(f.name, f.type);
    for (std::size_t k = kRecordSize[format]; k < record_length; ++k)
      schema_.add_attribute("extra_byte_" + std::to_string(k - kRecordSize[format]), ScalarType::u8);
  }

  Cloud schema() const override { return schema_.empty_like(); }
  Layout layout() const override { return layout_; }

  std::size_t read(Cloud& chunk, std::size_t max_points) override {
    const std::size_t n =
        static_cast<std::size_t>(std::min<std::uint64_t>(chunk_rows(schema_, max_points), count_ - done_));
    if (chunk.attributes.size() != schema_.attributes.size()) chunk = schema_.empty_like();
    chunk.resize(n);
    const std::size_t rec = layout_.record_length;
    buffer_.resize(n * rec);
    if (laz_)
      read_laz(n);
    else
      in_.read_exact(buffer_.data(), buffer_.size(), "point records");
    // Records to columns, in parallel (in the caller's arena): each row is its own.
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 16384),
                      [&](const tbb::blocked_range<std::size_t>& rows) {
                        decode(buffer_.data(), chunk, rows.begin(), rows.end());
                      });
    done_ += n;
    if (n == 0 && !tail_read_ && laz_) {  // the EVLRs, read when the chunk table was
      check_evlrs();
      tail_read_ = true;
    }
    if (n == 0 && !tail_read_) {
      in_.read_to_end(layout_.tail, ByteReader::kUnknown, "data after the point records");
      check_evlrs();
      tail_read_ = true;
    }
    return n;
  }

 private:
  // The VLRs (54-byte headers, each with its payload's length) must lie between the header and
  // the point data; a count or a length that runs past the point data is bad input.
  void check_vlrs(std::uint16_t header_size, std::uint32_t point_offset) const {
    const auto& h = layout_.head;
    const std::uint32_t count = get<std::uint32_t>(h, kVlrCount);
    std::uint64_t at = header_size;
    for (std::uint32_t i = 0; i < count; ++i) {
      if (at + kVlrHeader > point_offset)
        throw InputError(in_.path(), byte_pos(at),
                         "VLR " + std::to_string(i) + " of " + std::to_string(count) +
                             " runs past the offset to point data (" + std::to_string(point_offset) + ")");
      const std::uint64_t length = get<std::uint16_t>(h, static_cast<std::size_t>(at) + 20);
      if (at + kVlrHeader + length > point_offset)
        throw InputError(in_.path(), byte_pos(at + 20),
                         "VLR " + std::to_string(i) + "'s " + std::to_string(length) +
                             " bytes run past the offset to point data (" + std::to_string(point_offset) +
                             ")");
      at += kVlrHeader + length;
    }
  }

  // LAS 1.4's extended VLRs (60-byte headers, 64-bit lengths) must lie after the point records,
  // inside the file.
  void check_evlrs() const {
    const auto& h = layout_.head;
    if (layout_.version_minor < 4) return;
    const std::uint32_t count = get<std::uint32_t>(h, kEvlrCount);
    if (count == 0) return;
    const std::uint64_t point_end = h.size() + count_ * layout_.record_length;
    const std::uint64_t file_end = point_end + layout_.tail.size();
    std::uint64_t at = get<std::uint64_t>(h, kEvlrStart);
    if (at < point_end || at > file_end)
      throw InputError(in_.path(), byte_pos(kEvlrStart),
                       "start of the first EVLR (" + std::to_string(at) +
                           ") is not after the point records and inside the file (" +
                           std::to_string(file_end) + " bytes)");
    for (std::uint32_t i = 0; i < count; ++i) {
      if (file_end - at < kEvlrHeader)
        throw InputError(
            in_.path(), byte_pos(at),
            "EVLR " + std::to_string(i) + " of " + std::to_string(count) + " runs past the end of the file");
      const auto length = load<std::uint64_t>(layout_.tail.data() + (at - point_end) + 20, false);
      if (length > file_end - at - kEvlrHeader)
        throw InputError(in_.path(), byte_pos(at + 20),
                         "EVLR " + std::to_string(i) + "'s " + std::to_string(length) +
                             " bytes run past the end of the file");
      at += kEvlrHeader + length;
    }
  }

  // Records [first, last) of `records` into the chunk's rows, a column at a time (each a copy of one
  // fixed size, or a bit field).
  void decode(const std::uint8_t* records, Cloud& chunk, std::size_t first, std::size_t last) const {
    const std::size_t rec = layout_.record_length;
    double* xyz[3] = {chunk.x.data(), chunk.y.data(), chunk.z.data()};
    for (int a = 0; a < 3; ++a)
      for (std::size_t r = first; r < last; ++r)
        xyz[a][r] =
            load<std::int32_t>(records + r * rec + 4 * a, false) * layout_.scale[a] + layout_.offset[a];
    std::size_t k = 0;
    for (const auto& f : fields_) {
      std::uint8_t* col = chunk.attributes[k++].raw(0);
      const std::uint8_t* p = records + f.offset;
      if (f.bit_count) {
        const auto mask = static_cast<std::uint8_t>((1u << f.bit_count) - 1);
        for (std::size_t r = first; r < last; ++r)
          col[r] = static_cast<std::uint8_t>((p[r * rec] >> f.bit_shift) & mask);
        continue;
      }
      switch (size_of(f.type)) {  // LAS is little-endian, as is the host
        case 1:
          for (std::size_t r = first; r < last; ++r) col[r] = p[r * rec];
          break;
        case 2:
          for (std::size_t r = first; r < last; ++r) std::memcpy(col + 2 * r, p + r * rec, 2);
          break;
        case 4:
          for (std::size_t r = first; r < last; ++r) std::memcpy(col + 4 * r, p + r * rec, 4);
          break;
        default:
          for (std::size_t r = first; r < last; ++r) std::memcpy(col + 8 * r, p + r * rec, 8);
          break;
      }
    }
    for (std::size_t b = kRecordSize[layout_.point_format]; b < rec; ++b) {
      std::uint8_t* col = chunk.attributes[k++].raw(0);
      for (std::size_t r = first; r < last; ++r) col[r] = records[r * rec + b];
    }
  }

  // LAZ: the chunks in order. Runs of them are decoded in parallel into `decoded` (at most
  // batch_bytes of records, doubling from 1 MiB to kLazBatchBytes, so that a file whose chunks lie
  // about their points is refused before it sizes a large batch); a chunk too large for the batch
  // is decoded as its records are asked for.
  struct LazPoints {
    laz::Vlr vlr;
    std::vector<laz::Chunk> chunks;
    std::size_t next_chunk = 0;
    std::vector<std::uint8_t> decoded;
    std::size_t decoded_at = 0;       // bytes of `decoded` handed out
    std::uint64_t left_in_chunk = 0;  // of the chunk `reader` decodes
    std::optional<laz::ChunkReader> reader;
    std::size_t reader_chunk = 0;         // the chunk `reader` decodes
    std::vector<std::uint64_t> chunk_at;  // each chunk's offset in the file
    std::size_t batch_bytes = std::size_t{1} << 20;
  };
  static constexpr std::size_t kLazBatchBytes = std::size_t{64} << 20;

  // The LASzip VLR, the chunk table and the EVLRs of a LAZ file; the layout becomes the one of the
  // same points uncompressed (that VLR removed, the format's compression bit cleared), which is
  // what a LAS writer reproduces.
  LazPoints open_laz(std::uint16_t header_size, std::uint32_t point_offset) {
    const std::string& file = in_.path();
    auto& h = layout_.head;
    LazPoints z;
    std::uint64_t at = header_size, vlr_at = 0, vlr_size = 0;
    for (std::uint32_t i = 0; i < get<std::uint32_t>(h, kVlrCount); ++i) {
      const std::uint16_t length = get<std::uint16_t>(h, static_cast<std::size_t>(at) + 20);
      if (std::memcmp(h.data() + at + 2, laz::kVlrUser, sizeof laz::kVlrUser - 1) == 0 &&
          get<std::uint16_t>(h, static_cast<std::size_t>(at) + 18) == laz::kVlrRecord) {
        z.vlr = laz::parse_vlr(h.data() + at + kVlrHeader, length, file, at + kVlrHeader);
        vlr_at = at;
        vlr_size = kVlrHeader + length;
      }
      at += kVlrHeader + length;
    }
    if (vlr_size == 0)
      throw InputError(file, byte_pos(kFormat), "compressed (LAZ) point data without a LASzip VLR");
    const std::size_t item_bytes = laz::record_bytes_of(z.vlr);
    if (item_bytes != layout_.record_length)
      throw InputError(file, byte_pos(kRecordLength),
                       "the LASzip items hold " + std::to_string(item_bytes) + " bytes a point, the header " +
                           std::to_string(layout_.record_length));
    if (!in_.size_known())
      throw InputError(file, "", "a LAZ file must be a regular file (its chunk table is at its end)");
    RandomAccess file_at(file);
    const std::uint64_t size = file_at.size();
    // The EVLRs (LAS 1.4) follow the point data (and its chunk table).
    std::uint64_t tail_at = size;
    if (layout_.version_minor >= 4 && get<std::uint32_t>(h, kEvlrCount) > 0) {
      tail_at = get<std::uint64_t>(h, kEvlrStart);
      if (tail_at < point_offset || tail_at > size)
        throw InputError(file, byte_pos(kEvlrStart), "the first EVLR is not after the LAZ point data");
    }
    z.chunks = read_chunk_table(file_at, point_offset, tail_at, z.vlr.variable_chunks());
    std::uint64_t points = 0, bytes = 0;
    for (std::size_t c = 0; c < z.chunks.size(); ++c) {
      auto& ch = z.chunks[c];
      if (!z.vlr.variable_chunks())
        ch.points = std::min<std::uint64_t>(z.vlr.chunk_size, count_ - std::min(count_, points));
      if (ch.points > (ch.bytes + 1) * kMaxLazPointsPerByte)
        throw InputError(file, byte_pos(point_offset),
                         "LAZ chunk " + std::to_string(c) + " claims " + std::to_string(ch.points) +
                             " points in " + std::to_string(ch.bytes) + " bytes");
      z.chunk_at.push_back(point_offset + 8 + bytes);
      points += ch.points;
      bytes += ch.bytes;
    }
    if (points != count_ || bytes > tail_at - point_offset)
      throw InputError(file, byte_pos(point_offset),
                       "the LAZ chunks hold " + std::to_string(points) + " points in " +
                           std::to_string(bytes) + " bytes; the header claims " + std::to_string(count_) +
                           " points and " + std::to_string(tail_at - point_offset) + " bytes of point data");
    // The same points as LAS: the LASzip VLR out, the compression bit cleared, the EVLRs after
    // the records.
    h.erase(h.begin() + static_cast<std::ptrdiff_t>(vlr_at),
            h.begin() + static_cast<std::ptrdiff_t>(vlr_at + vlr_size));
    put<std::uint32_t>(h, kVlrCount, get<std::uint32_t>(h, kVlrCount) - 1);
    put<std::uint32_t>(h, kPointOffset, static_cast<std::uint32_t>(h.size()));
    h[kFormat] = layout_.point_format;
    layout_.tail.resize(static_cast<std::size_t>(size - tail_at));
    file_at.read(tail_at, layout_.tail.data(), layout_.tail.size(), "the EVLRs");
    if (layout_.version_minor >= 4 && get<std::uint32_t>(h, kEvlrCount) > 0)
      put<std::uint64_t>(h, kEvlrStart, h.size() + count_ * layout_.record_length);
    return z;
  }

  // A chunked LAZ file's chunk table: its offset in the 8 bytes before the chunks (or, where that is
  // -1, in the file's last 8), then version 0, the chunk count and the coded entries.
  std::vector<laz::Chunk> read_chunk_table(RandomAccess& file_at, std::uint32_t point_offset,
                                           std::uint64_t tail_at, bool variable) {
    const std::string& file = in_.path();
    std::int64_t table_at = 0;
    in_.read_exact(&table_at, 8, "the LAZ chunk table offset");
    const std::uint64_t data_start = point_offset + 8;
    if (table_at == -1)
      table_at = static_cast<std::int64_t>(
          file_at.read_u64(file_at.size() - 8, "the chunk table offset at the end"));
    if (table_at < static_cast<std::int64_t>(data_start) ||
        static_cast<std::uint64_t>(table_at) + 8 > tail_at)
      throw InputError(
          file, byte_pos(point_offset),
          "the LAZ chunk table offset " + std::to_string(table_at) + " is not inside the point data");
    const std::uint64_t table = static_cast<std::uint64_t>(table_at);
    std::uint8_t head8[8];
    file_at.read(table, head8, 8, "the LAZ chunk table");
    const auto version = load<std::uint32_t>(head8, false), count = load<std::uint32_t>(head8 + 4, false);
    if (version != 0)
      throw InputError(file, byte_pos(table),
                       "LAZ chunk table version " + std::to_string(version) + " (0 is known)");
    if (count > (table - data_start) / layout_.record_length)  // each chunk starts with a raw record
      throw InputError(file, byte_pos(table + 4),
                       "the LAZ chunk table claims " + std::to_string(count) + " chunks in " +
                           std::to_string(table - data_start) + " bytes");
    std::vector<std::uint8_t> coded(static_cast<std::size_t>(tail_at - table - 8));
    file_at.read(table + 8, coded.data(), coded.size(), "the LAZ chunk table");
    std::vector<laz::Chunk> chunks;
    try {
      chunks = laz::decode_chunk_table(coded.data(), coded.size(), count, variable);
    } catch (const laz::CorruptStream& e) {
      throw InputError(file, byte_pos(table + 8), std::string("the LAZ chunk table is damaged: ") + e.what());
    }
    std::uint64_t bytes = 0;
    for (const auto& c : chunks) bytes += c.bytes;
    if (bytes > table - data_start)
      throw InputError(file, byte_pos(table),
                       "the LAZ chunk table's " + std::to_string(bytes) + " bytes of chunks run past it");
    return chunks;
  }

  // The next n records of a LAZ file into buffer_.
  void read_laz(std::size_t n) {
    LazPoints& z = *laz_;
    const std::size_t rec = layout_.record_length;
    std::uint8_t* out = buffer_.data();
    while (n > 0) {
      std::size_t take = 0;
      if (z.decoded_at < z.decoded.size()) {
        take = std::min(n, (z.decoded.size() - z.decoded_at) / rec);
        std::memcpy(out, z.decoded.data() + z.decoded_at, take * rec);
        z.decoded_at += take * rec;
      } else if (z.left_in_chunk > 0) {
        take = static_cast<std::size_t>(std::min<std::uint64_t>(n, z.left_in_chunk));
        decoding_chunk(z.reader_chunk, [&] { z.reader->read(take, out); });
        z.left_in_chunk -= take;
      } else {
        decode_laz_chunks();
        continue;
      }
      out += take * rec;
      n -= take;
    }
  }

  // The next run of chunks whose records fit kLazBatchBytes, decoded in parallel (in the caller's
  // arena); or the next chunk alone, set up to decode as it is read, where it is larger than that.
  void decode_laz_chunks() {
    LazPoints& z = *laz_;
    const std::size_t rec = layout_.record_length;
    if (z.next_chunk >= z.chunks.size())
      throw InputError(in_.path(), "", "the LAZ chunks end before the header's point count");
    const laz::Chunk& first = z.chunks[z.next_chunk];
    const std::size_t batch = z.batch_bytes;
    z.batch_bytes = std::min(2 * batch, kLazBatchBytes);
    if (first.points * rec > batch) {
      z.reader_chunk = z.next_chunk++;
      z.reader.emplace(z.vlr, read_chunk_bytes(first));
      z.left_in_chunk = first.points;
      return;
    }
    std::vector<std::vector<std::uint8_t>> bytes;
    std::vector<std::size_t> starts;  // of each chunk's records in `decoded`
    std::size_t total = 0;
    while (z.next_chunk < z.chunks.size() && total + z.chunks[z.next_chunk].points * rec <= batch) {
      const laz::Chunk& c = z.chunks[z.next_chunk++];
      starts.push_back(total);
      total += static_cast<std::size_t>(c.points) * rec;
      bytes.push_back(read_chunk_bytes(c));
    }
    z.decoded.resize(total);
    z.decoded_at = 0;
    const std::size_t first_chunk = z.next_chunk - bytes.size();
    tbb::parallel_for(std::size_t{0}, bytes.size(), [&](std::size_t i) {
      const auto points = static_cast<std::size_t>(z.chunks[first_chunk + i].points);
      decoding_chunk(first_chunk + i, [&] {
        laz::ChunkReader(z.vlr, std::move(bytes[i])).read(points, z.decoded.data() + starts[i]);
      });
    });
  }

  // Runs `decode` on chunk c, a damaged chunk refused with the file, the chunk and its offset.
  template <class F>
  void decoding_chunk(std::size_t c, F&& decode) const {
    try {
      decode();
    } catch (const laz::CorruptStream& e) {
      throw InputError(in_.path(), byte_pos(laz_->chunk_at[c]),
                       "LAZ chunk " + std::to_string(c) + " of " + std::to_string(laz_->chunks.size()) +
                           " is damaged: " + e.what());
    }
  }

  std::vector<std::uint8_t> read_chunk_bytes(const laz::Chunk& c) {
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(c.bytes));
    in_.read_exact(bytes.data(), bytes.size(), "a LAZ chunk");
    return bytes;
  }

  ByteReader in_;
  LasLayout layout_;
  Cloud schema_;
  std::vector<Field> fields_;
  std::uint64_t count_ = 0, done_ = 0;
  bool tail_read_ = false;
  std::vector<std::uint8_t> buffer_;
  std::unique_ptr<LazPoints> laz_;
};

class LasSink final : public ChunkSink {
 public:
  LasSink(const std::string& path, LasLayout layout, const Cloud& schema, std::uint64_t count, bool compress)
      : out_(path), layout_(std::move(layout)), count_(count) {
    if (compress) start_laz();
    fields_ = fields_of(layout_.point_format);
    const std::size_t extra = layout_.record_length - kRecordSize[layout_.point_format];
    for (const auto& f : fields_) {
      if (std::string_view(f.name) == "return_number") return_field_ = columns_.size();
      columns_.push_back(find(schema, f.name, f.type));
    }
    for (std::size_t b = 0; b < extra; ++b)
      columns_.push_back(find(schema, "extra_byte_" + std::to_string(b), ScalarType::u8));
    for (std::size_t k = 0; k < schema.attributes.size(); ++k)
      if (std::find(columns_.begin(), columns_.end(), static_cast<int>(k)) == columns_.end())
        dropped_.push_back(schema.attributes[k].name());
    out_.write(layout_.head.data(), layout_.head.size());  // rewritten with the final counts on commit
    if (laz_) out_.write(std::string(8, '\0'));            // the chunk table's offset, known at the end
    if (layout_.point_format <= 5 && count > std::numeric_limits<std::uint32_t>::max() &&
        layout_.version_minor < 4)
      throw OutputError(path, "more than 2^32 points need LAS 1.4");
  }

  void write(const Cloud& chunk) override {
    const std::size_t rec = layout_.record_length;
    buffer_.assign(chunk.size() * rec, 0);
    for (std::size_t r = 0; r < chunk.size(); ++r) encode(chunk, r, buffer_.data() + r * rec);
    if (laz_)
      for (std::size_t r = 0; r < chunk.size(); ++r) compress_record(buffer_.data() + r * rec);
    else
      out_.write(buffer_.data(), buffer_.size());
    written_ += chunk.size();
  }

  void commit() override {
    if (written_ != count_)
      throw OutputError(out_.path(), "internal: " + std::to_string(written_) + " points written, " +
                                         std::to_string(count_) + " declared");
    std::uint64_t point_end = layout_.head.size() + count_ * layout_.record_length;
    if (laz_) point_end = finish_laz();
    out_.write(layout_.tail.data(), layout_.tail.size());
    patch_header(point_end);
    out_.commit();
  }

  std::vector<std::string> dropped() const override { return dropped_; }

 private:
  static int find(const Cloud& schema, const std::string& name, ScalarType) {
    for (std::size_t k = 0; k < schema.attributes.size(); ++k)
      if (schema.attributes[k].name() == name) return static_cast<int>(k);
    return -1;  // written as zero
  }

  std::int32_t quantize(double v, int axis) {
    const std::optional<std::int32_t> q = scaled_int32(v, layout_.scale[axis], layout_.offset[axis]);
    if (!q)
      throw OutputError(out_.path(), std::string("coordinate ") + "xyz"[axis] + " = " + std::to_string(v) +
                                         " does not fit the LAS scale " +
                                         std::to_string(layout_.scale[axis]) + " and offset " +
                                         std::to_string(layout_.offset[axis]));
    const std::int32_t i = *q;
    const double back = i * layout_.scale[axis] + layout_.offset[axis];
    if (first_) {
      min_[axis] = max_[axis] = back;
    } else {
      min_[axis] = std::min(min_[axis], back);
      max_[axis] = std::max(max_[axis], back);
    }
    return i;
  }

  void encode(const Cloud& chunk, std::size_t r, std::uint8_t* p) {
    store<std::int32_t>(p, quantize(chunk.x[r], 0), false);
    store<std::int32_t>(p + 4, quantize(chunk.y[r], 1), false);
    store<std::int32_t>(p + 8, quantize(chunk.z[r], 2), false);
    first_ = false;
    std::size_t k = 0;
    for (const auto& f : fields_) {
      const int c = columns_[k++];
      if (c < 0) continue;
      const auto& col = chunk.attributes[c];
      std::uint8_t value[8];
      if (col.type() == f.type)
        std::memcpy(value, col.raw(r), size_of(f.type));
      else
        store_as(f.type, col.get(r), value);
      if (f.bit_count) {
        const std::uint8_t mask = static_cast<std::uint8_t>(((1u << f.bit_count) - 1) << f.bit_shift);
        p[f.offset] = static_cast<std::uint8_t>((p[f.offset] & ~mask) | ((value[0] << f.bit_shift) & mask));
        if (k - 1 == return_field_) count_return(value[0]);
      } else {
        std::memcpy(p + f.offset, value, size_of(f.type));
      }
    }
    for (std::size_t b = kRecordSize[layout_.point_format]; b < layout_.record_length; ++b) {
      const int c = columns_[k++];
      if (c >= 0) p[b] = *chunk.attributes[c].raw(r);
    }
  }

  void count_return(std::uint8_t n) {
    if (n >= 1 && n <= 15) ++by_return_[n - 1];
  }

  // point_end: where the points (and a LAZ file's chunk table) end, the tail begins.
  void patch_header(std::uint64_t point_end) {
    auto& h = layout_.head;
    const bool legacy_ok = layout_.point_format <= 5 && count_ <= std::numeric_limits<std::uint32_t>::max();
    put<std::uint32_t>(h, kLegacyCount, legacy_ok ? static_cast<std::uint32_t>(count_) : 0);
    for (int k = 0; k < 5; ++k)
      put<std::uint32_t>(h, kLegacyByReturn + 4 * k,
                         legacy_ok ? static_cast<std::uint32_t>(by_return_[k]) : 0);
    for (int a = 0; a < 3; ++a) {
      put<double>(h, kMaxX + 16 * a, count_ ? max_[a] : 0.0);
      put<double>(h, kMaxX + 16 * a + 8, count_ ? min_[a] : 0.0);
    }
    if (layout_.version_minor >= 4) {
      put<std::uint64_t>(h, kCount, count_);
      for (int k = 0; k < 15; ++k) put<std::uint64_t>(h, kByReturn + 8 * k, by_return_[k]);
    }
    // Offsets into the tail move when the number of points differs from the template's.
    const std::uint64_t old_end = point_end_of_template_();
    auto shift = [&](std::size_t at) {
      const auto v = get<std::uint64_t>(h, at);
      if (v >= old_end && v != 0) put<std::uint64_t>(h, at, v - old_end + point_end);
    };
    if (layout_.version_minor >= 3) shift(kWaveformStart);
    if (layout_.version_minor >= 4) shift(kEvlrStart);
    out_.rewrite_at(0, h.data(), h.size());
  }

  std::uint64_t point_end_of_template_() const {
    if (laz_ && template_end_) return template_end_;
    return layout_.head.size() + las_point_count(layout_) * layout_.record_length;
  }

  // LAZ: the LASzip VLR added after the others and the compression bit set, the records compressed
  // a chunk of 50,000 at a time after the chunk table's offset.
  static constexpr std::uint32_t kLazChunk = 50000;
  struct LazOut {
    laz::Vlr vlr;
    std::optional<laz::ChunkWriter> chunk;
    std::vector<laz::Chunk> chunks;
    std::uint64_t bytes = 0;  // of the chunks written
  };

  void start_laz() {
    const std::uint8_t format = layout_.point_format;
    laz_ = std::make_unique<LazOut>();
    laz_->vlr = laz::vlr_for(format, layout_.record_length - kRecordSize[format], kLazChunk);
    const laz::Vlr& v = laz_->vlr;
    // The VLR: 54-byte header (reserved, user id, record id, length, description), then the payload.
    std::vector<std::uint8_t> payload(34 + 6 * v.items.size(), 0);
    store<std::uint16_t>(payload.data(), v.compressor, false);
    payload[4] = 3;  // LASzip version 3.4, as other writers of these items say
    payload[5] = 4;
    store<std::uint32_t>(payload.data() + 12, v.chunk_size, false);
    store<std::int64_t>(payload.data() + 16, -1, false);  // no special EVLRs
    store<std::int64_t>(payload.data() + 24, -1, false);
    store<std::uint16_t>(payload.data() + 32, static_cast<std::uint16_t>(v.items.size()), false);
    for (std::size_t i = 0; i < v.items.size(); ++i) {
      store<std::uint16_t>(payload.data() + 34 + 6 * i, v.items[i].type, false);
      store<std::uint16_t>(payload.data() + 36 + 6 * i, v.items[i].size, false);
      store<std::uint16_t>(payload.data() + 38 + 6 * i, v.items[i].version, false);
    }
    std::vector<std::uint8_t> vlr(kVlrHeader, 0);
    std::memcpy(vlr.data() + 2, laz::kVlrUser, sizeof laz::kVlrUser - 1);
    store<std::uint16_t>(vlr.data() + 18, laz::kVlrRecord, false);
    store<std::uint16_t>(vlr.data() + 20, static_cast<std::uint16_t>(payload.size()), false);
    const char description[] = "lsproj LAZ (LASzip compatible)";
    std::memcpy(vlr.data() + 22, description, sizeof description - 1);
    vlr.insert(vlr.end(), payload.begin(), payload.end());
    auto& h = layout_.head;
    const std::uint64_t old_end = point_end_of_template_();
    // After the last VLR: bytes a writer left between the VLRs and the points stay after it.
    h.insert(h.begin() + static_cast<std::ptrdiff_t>(end_of_vlrs(h)), vlr.begin(), vlr.end());
    put<std::uint32_t>(h, kVlrCount, get<std::uint32_t>(h, kVlrCount) + 1);
    put<std::uint32_t>(h, kPointOffset, static_cast<std::uint32_t>(h.size()));
    h[kFormat] = static_cast<std::uint8_t>(format | 0x80);
    template_end_ = old_end;
  }

  void compress_record(const std::uint8_t* record) {
    LazOut& z = *laz_;
    if (!z.chunk) z.chunk.emplace(z.vlr);
    z.chunk->write(record);
    if (z.chunk->points() == kLazChunk) close_chunk();
  }

  void close_chunk() {
    LazOut& z = *laz_;
    const std::size_t points = z.chunk->points();
    const std::vector<std::uint8_t> bytes = z.chunk->finish();
    out_.write(bytes.data(), bytes.size());
    z.chunks.push_back({points, bytes.size()});
    z.bytes += bytes.size();
    z.chunk.reset();
  }

  // The last chunk, the chunk table and its offset; returns where the table ends.
  std::uint64_t finish_laz() {
    LazOut& z = *laz_;
    if (z.chunk) close_chunk();
    const std::uint64_t table = layout_.head.size() + 8 + z.bytes;
    std::uint8_t head8[8];
    store<std::uint32_t>(head8, 0, false);
    store<std::uint32_t>(head8 + 4, static_cast<std::uint32_t>(z.chunks.size()), false);
    out_.write(head8, 8);
    const std::vector<std::uint8_t> coded = laz::encode_chunk_table(z.chunks, false);
    out_.write(coded.data(), coded.size());
    std::uint8_t at[8];
    store<std::int64_t>(at, static_cast<std::int64_t>(table), false);
    out_.rewrite_at(layout_.head.size(), at, 8);
    return table + 8 + coded.size();
  }

  AtomicFile out_;
  LasLayout layout_;
  std::uint64_t count_ = 0, written_ = 0;
  std::unique_ptr<LazOut> laz_;
  std::uint64_t template_end_ = 0;  // LAZ: the input template's end of points, before the VLR was added
  std::vector<Field> fields_;
  std::vector<int> columns_;
  std::size_t return_field_ =
      std::numeric_limits<std::size_t>::max();  // counted by return (the header's table)
  std::vector<std::string> dropped_;            // the schema's attributes no field holds
  std::vector<std::uint8_t> buffer_;
  std::array<std::uint64_t, 15> by_return_{};
  double min_[3] = {0, 0, 0}, max_[3] = {0, 0, 0};
  bool first_ = true;
};

}  // namespace

std::vector<std::pair<std::string, ScalarType>> las_fields(std::uint8_t point_format) {
  std::vector<std::pair<std::string, ScalarType>> r;
  for (const auto& f : fields_of(point_format)) r.emplace_back(f.name, f.type);
  return r;
}

std::uint64_t las_point_count(const LasLayout& layout) {
  const auto& h = layout.head;
  if (h.size() < kCount + 8) return h.size() >= kLegacyCount + 4 ? get<std::uint32_t>(h, kLegacyCount) : 0;
  std::uint64_t n = get<std::uint32_t>(h, kLegacyCount);
  if (layout.version_minor >= 4) {
    const auto n64 = get<std::uint64_t>(h, kCount);
    if (n64 != 0 || layout.point_format >= 6) n = n64;
  }
  return n;
}

std::unique_ptr<ChunkSource> open_las_source(const std::string& path) {
  return std::make_unique<LasSource>(path);
}

std::unique_ptr<ChunkSink> open_las_sink(const std::string& path, const LasLayout& layout,
                                         const Cloud& schema, std::uint64_t count, bool compress) {
  return std::make_unique<LasSink>(path, layout, schema, count, compress);
}

LasLayout las_layout(std::uint8_t version_minor, std::uint8_t point_format, std::uint16_t extra_bytes,
                     const double scale[3], const double offset[3]) {
  if (version_minor < 2 || version_minor > 4)
    throw std::invalid_argument("LAS version must be 1.2, 1.3 or 1.4");
  if (point_format > 10 || (point_format > 5 && version_minor < 4) || (point_format > 3 && version_minor < 3))
    throw std::invalid_argument("LAS point format " + std::to_string(point_format) +
                                " needs a later version");
  LasLayout l;
  l.version_minor = version_minor;
  l.point_format = point_format;
  l.record_length = static_cast<std::uint16_t>(kRecordSize[point_format] + extra_bytes);
  const std::uint16_t header_size = version_minor >= 4 ? 375 : version_minor == 3 ? 235 : 227;
  l.head.assign(header_size, 0);
  auto& h = l.head;
  std::memcpy(h.data(), "LASF", 4);
  h[24] = 1;
  h[kVersionMinor] = version_minor;
  const char software[] = "lsproj";
  std::memcpy(h.data() + 58, software, sizeof software - 1);
  put<std::uint16_t>(h, kHeaderSize, header_size);
  put<std::uint32_t>(h, kPointOffset, header_size);
  h[kFormat] = point_format;
  put<std::uint16_t>(h, kRecordLength, l.record_length);
  for (int a = 0; a < 3; ++a) {
    l.scale[a] = scale[a];
    l.offset[a] = offset[a];
    put<double>(h, kScale + 8 * a, scale[a]);
    put<double>(h, kOffset + 8 * a, offset[a]);
  }
  if (point_format >= 6) put<std::uint16_t>(h, 6, 0x10);  // global encoding: WKT bit, required for 6-10
  return l;
}

LasLayout las_layout_for(const Cloud& schema, const Bounds& bounds, bool legacy_formats) {
  double scale[3], offset[3];
  for (int a = 0; a < 3; ++a) {
    const double lo = bounds.empty ? 0.0 : bounds.min[a], hi = bounds.empty ? 0.0 : bounds.max[a];
    const double extent = hi > lo ? hi - lo : std::max(std::abs(lo), 1.0);
    // About 1e7-1e8 steps over the extent: int32 holds it, and precision stays relative to it.
    scale[a] = std::pow(10.0, std::floor(std::log10(extent)) - 7);
    offset[a] = std::nearbyint((lo + hi) / 2 / scale[a]) * scale[a];
  }
  if (legacy_formats) {  // LAS 1.2's formats 0-3: GPS time and colour where the points have them
    const std::uint8_t format =
        static_cast<std::uint8_t>((schema.find("gps_time") ? 1 : 0) + (schema.find("red") ? 2 : 0));
    return las_layout(2, format, 0, scale, offset);
  }
  const std::uint8_t format = schema.find("nir") ? 8 : schema.find("red") ? 7 : 6;
  return las_layout(4, format, 0, scale, offset);
}

}  // namespace lsproj::io
