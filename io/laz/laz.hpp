// LAZ (LASzip) point data, both ways: the LASzip VLR naming the compressed items, the chunk table,
// and the chunks themselves (each one's first record raw, then the arithmetic-coded rest). Point
// formats 0-5 are coded point by point (compressor 2: POINT10, GPSTIME11, RGB12 and BYTE version 2,
// WAVEPACKET13 version 1); formats 6-10 in layers, a coded stream per field group and scanner
// channel contexts (compressor 3: POINT14, RGB14, RGBNIR14, WAVEPACKET14 and BYTE14 version 3).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace lsproj::io::laz {

inline constexpr char kVlrUser[] = "laszip encoded";
inline constexpr std::uint16_t kVlrRecord = 22204;

enum ItemType : std::uint16_t {
  kByte = 0,
  kPoint10 = 6,
  kGpsTime11 = 7,
  kRgb12 = 8,
  kWavePacket13 = 9,
  kPoint14 = 10,
  kRgb14 = 11,
  kRgbNir14 = 12,
  kWavePacket14 = 13,
  kByte14 = 14
};
inline constexpr std::uint16_t kPointwise = 2, kLayered = 3;  // the VLR's compressor

struct Item {
  std::uint16_t type = 0, size = 0, version = 0;
};

struct Vlr {
  std::uint16_t compressor = 0, coder = 0;
  std::uint32_t chunk_size = 0;  // 0xFFFFFFFF: variable chunks
  std::vector<Item> items;
  bool variable_chunks() const { return chunk_size == 0xFFFFFFFFu; }
};

// The bytes of a record its items hold.
std::size_t record_bytes_of(const Vlr& vlr);

// The reason a chunk of `bytes` bytes is refused where its head alone takes `needed`.
std::string too_short(std::size_t bytes, std::size_t needed);

// The VLR LASzip writes for LAS point format `format` (0-10) with `extra` bytes after its fields,
// in chunks of `chunk_size` points.
Vlr vlr_for(std::uint8_t format, std::size_t extra, std::uint32_t chunk_size);

// The LASzip VLR's payload; throws InputError (file, `at` its position) where it is malformed or
// names items this reader does not decode.
Vlr parse_vlr(const std::uint8_t* p, std::size_t n, const std::string& file, std::uint64_t at);

struct Chunk {
  std::uint64_t points = 0, bytes = 0;
};
// The chunk table's entries from the bytes after its 8-byte head (version 0, chunk count).
std::vector<Chunk> decode_chunk_table(const std::uint8_t* p, std::size_t n, std::uint32_t count,
                                      bool variable);

class ChunkDecoding;
class ChunkEncoding;

// One chunk's records decoded in order, a few at a time (the records' bytes: the items in order).
// A chunk shorter than its head, layer byte counts past its end or damaged coded data throw
// CorruptStream (laz_codec.hpp).
class ChunkReader {
 public:
  // The chunk's bytes (kept: they are read as decoding goes on).
  ChunkReader(const Vlr& vlr, std::vector<std::uint8_t> bytes);
  ~ChunkReader();
  ChunkReader(ChunkReader&&) noexcept;
  ChunkReader& operator=(ChunkReader&&) noexcept;
  // The next `count` records into `records` (record_bytes() each).
  void read(std::size_t count, std::uint8_t* records);

 private:
  std::unique_ptr<ChunkDecoding> body_;
};

// One chunk's records encoded in order (the inverse of ChunkReader): the first raw, the rest
// arithmetic-coded with the items' models.
class ChunkWriter {
 public:
  explicit ChunkWriter(const Vlr& vlr);
  ~ChunkWriter();
  void write(const std::uint8_t* record);
  std::size_t points() const { return points_; }
  // The chunk's bytes; the writer is done.
  std::vector<std::uint8_t> finish();

 private:
  std::unique_ptr<ChunkEncoding> body_;
  std::size_t points_ = 0;
};

// The chunk table's coded entries (what decode_chunk_table reads).
std::vector<std::uint8_t> encode_chunk_table(const std::vector<Chunk>& chunks, bool variable);

}  // namespace lsproj::io::laz
