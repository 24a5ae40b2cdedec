// The codings the LASzip items share, both ways: GPS times, colours, extra bytes and wave packets
// are coded alike by the pointwise items (formats 0-5) and the layered ones (formats 6-10); the
// layered ones keep one set of these states per scanner channel. Internal to io/laz*.cpp.
#pragma once

#include "io/laz/codec.hpp"
#include "io/laz/laz.hpp"

#include <array>
#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

namespace lsproj::io::laz {

template <class T>
T load_le(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof v);  // LAS is little-endian, as is the host
  return v;
}
template <class T>
void store_le(std::uint8_t* p, T v) {
  std::memcpy(p, &v, sizeof v);
}

inline std::uint8_t fold(std::int32_t v) {
  return static_cast<std::uint8_t>(v);
}
inline std::int32_t clamp_byte(std::int32_t v) {
  return v <= 0 ? 0 : v >= 255 ? 255 : v;
}

// The median of the last five values added (starting from five zeros), kept sorted.
class Median5 {
 public:
  std::int32_t get() const { return v_[2]; }
  void add(std::int32_t x);

 private:
  std::array<std::int32_t, 5> v_{};
  bool high_ = true;
};

// Symbol models created when their context first occurs (most contexts never do).
class LazyModels {
 public:
  explicit LazyModels(std::uint32_t symbols = 256) : symbols_(symbols) {}
  SymbolModel& operator[](std::uint8_t context) {
    auto& m = models_[context];
    if (!m) m = std::make_unique<SymbolModel>(symbols_);
    return *m;
  }

 private:
  std::uint32_t symbols_;
  std::array<std::unique_ptr<SymbolModel>, 256> models_;
};

// GPS times (a double's bits): four sequences of times, each predicted from its last difference
// times a small multiple, or coded whole. The pointwise item (GPSTIME11 v2) also codes "unchanged";
// the layered one (POINT14 v3) is only coded where the time changed, so its symbols are one fewer.
class GpsTimeCoder {
 public:
  explicit GpsTimeCoder(bool layered);
  void begin(std::int64_t t) { time_[0] = t; }
  std::int64_t decode(Decoder& d);
  void encode(Encoder& e, std::int64_t t);

 private:
  static constexpr std::int32_t kMulti = 500, kMultiMinus = -10;
  std::int32_t scaled_difference(Decoder& d, std::int32_t multi);
  void code_multiple(Encoder& e, std::int32_t d);
  void decode_full(Decoder& d);
  std::uint32_t off_;  // 1 where "unchanged" has a symbol (v2), else 0
  std::int64_t time_[4] = {};
  std::int32_t diff_[4] = {}, extreme_[4] = {};
  std::uint32_t last_ = 0, next_ = 0;
  SymbolModel multi_, zero_diff_;
  IntegerDecoder ic_{32, 9};
};

// RGB (three u16): which bytes changed, green's and blue's predicted from red's change.
struct RgbModels {
  SymbolModel used{128};
  std::vector<SymbolModel> diff = std::vector<SymbolModel>(6, SymbolModel(256));
};
void decode_rgb(Decoder& d, RgbModels& m, const std::uint16_t last[3], std::uint16_t out[3]);
void encode_rgb(Encoder& e, RgbModels& m, const std::uint16_t last[3], const std::uint16_t v[3]);

// NIR (one u16, layered items only): which of its bytes changed, each from the last.
struct NirModels {
  SymbolModel used{4};
  SymbolModel diff[2] = {SymbolModel(256), SymbolModel(256)};
};
std::uint16_t decode_nir(Decoder& d, NirModels& m, std::uint16_t last);
void encode_nir(Encoder& e, NirModels& m, std::uint16_t last, std::uint16_t v);

// A wave packet (29 bytes: descriptor index, then offset u64, size u32, return point and x y z as
// f32 bits): the offset as the last one, the one after it, a 32-bit difference or whole.
struct WavePacketModels {
  SymbolModel index{256};
  SymbolModel offset_kind[4] = {SymbolModel(4), SymbolModel(4), SymbolModel(4), SymbolModel(4)};
  IntegerDecoder ic_offset{32}, ic_size{32}, ic_return_point{32}, ic_xyz{32, 3};
  std::int32_t last_offset_diff = 0;
  std::uint32_t last_kind = 0;
};
// `last` and `item` are the 28 bytes after the descriptor index; the index is item[-1].
void decode_wave_packet(Decoder& d, WavePacketModels& m, const std::uint8_t* last, std::uint8_t* item);
void encode_wave_packet(Encoder& e, WavePacketModels& m, const std::uint8_t* last, const std::uint8_t* item);

// The layered chunk bodies (laz_layered.cpp): LASzip's compressor 3, point formats 6-10.
class ChunkDecoding {
 public:
  virtual ~ChunkDecoding() = default;
  virtual void read(std::size_t count, std::uint8_t* records) = 0;
};
class ChunkEncoding {
 public:
  virtual ~ChunkEncoding() = default;
  virtual void write(const std::uint8_t* record) = 0;
  virtual std::vector<std::uint8_t> finish() = 0;
};
std::unique_ptr<ChunkDecoding> layered_chunk_decoding(const Vlr& vlr, std::vector<std::uint8_t> bytes);
std::unique_ptr<ChunkEncoding> layered_chunk_encoding(const Vlr& vlr);

}  // namespace lsproj::io::laz
