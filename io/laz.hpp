// LAZ (LASzip) point data, both ways: the LASzip VLR naming the compressed items, the chunk table,
// and the chunks themselves (each one's first record raw, then the arithmetic-coded rest). Items:
// POINT10, GPSTIME11, RGB12 and BYTE in version 2, the point formats 0-3 of LAS 1.0-1.4.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace lsproj::io::laz {

inline constexpr char kVlrUser[] = "laszip encoded";
inline constexpr std::uint16_t kVlrRecord = 22204;

enum ItemType : std::uint16_t { kByte = 0, kPoint10 = 6, kGpsTime11 = 7, kRgb12 = 8, kPoint14 = 10 };

struct Item {
  std::uint16_t type = 0, size = 0, version = 0;
};

struct Vlr {
  std::uint16_t compressor = 0, coder = 0;
  std::uint32_t chunk_size = 0;  // 0xFFFFFFFF: variable chunks
  std::vector<Item> items;
  bool variable_chunks() const { return chunk_size == 0xFFFFFFFFu; }
};

// The LASzip VLR's payload; throws InputError (file, `at` its position) where it is malformed or
// names items this reader does not decode.
Vlr parse_vlr(const std::uint8_t* p, std::size_t n, const std::string& file, std::uint64_t at);

struct Chunk {
  std::uint64_t points = 0, bytes = 0;
};
// The chunk table's entries from the bytes after its 8-byte head (version 0, chunk count).
std::vector<Chunk> decode_chunk_table(const std::uint8_t* p, std::size_t n, std::uint32_t count,
                                      bool variable);

class ItemDecoder;
class ItemEncoder;
class Decoder;
class Encoder;

// One chunk's records decoded in order, a few at a time (the records' bytes: the items in order).
class ChunkReader {
 public:
  // The chunk's bytes (kept: they are read as decoding goes on).
  ChunkReader(const Vlr& vlr, std::vector<std::uint8_t> bytes);
  ~ChunkReader();
  ChunkReader(ChunkReader&&) noexcept;
  ChunkReader& operator=(ChunkReader&&) noexcept;
  // The next `count` records into `records` (record_bytes() each).
  void read(std::size_t count, std::uint8_t* records);
  std::size_t record_bytes() const { return record_bytes_; }

 private:
  const Vlr* vlr_;
  std::vector<std::uint8_t> bytes_;
  std::size_t record_bytes_ = 0;
  bool started_ = false;
  std::vector<std::unique_ptr<ItemDecoder>> items_;
  std::unique_ptr<Decoder> decoder_;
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
  const Vlr* vlr_;
  std::size_t record_bytes_ = 0, points_ = 0;
  std::vector<std::uint8_t> first_;
  std::vector<std::unique_ptr<ItemEncoder>> items_;
  std::unique_ptr<Encoder> encoder_;
};

// The chunk table's coded entries (what decode_chunk_table reads).
std::vector<std::uint8_t> encode_chunk_table(const std::vector<Chunk>& chunks, bool variable);

}  // namespace lsproj::io::laz
