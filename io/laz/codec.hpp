// LASzip's entropy coding: the adaptive arithmetic (range) coder, its bit and symbol models, and
// the integer "corrector" coding the point items are built on, both ways. Written from the
// LAZ format's description (an adaptive multi-symbol range coder after Said's FastAC, 32-bit
// state, model tables rebuilt at growing intervals).
//
// A decoder stays in bounds by construction: it holds value < length, which a valid stream always
// does and which every step keeps (each symbol's interval [x, y) holds value, renormalising shifts
// both alike), so it checks that once, where the state is loaded, and every index it derives from
// the state then lies inside its model. A stream that breaks it, or that asks for more than a few
// bytes past its end (an encoder writes what its decoder reads), throws CorruptStream.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace lsproj::io::laz {

// Damaged coded data; the reader adds the file and the chunk.
class CorruptStream : public std::runtime_error {
 public:
  explicit CorruptStream(const std::string& what) : std::runtime_error(what) {}
};

// A binary model: the probability of a 0, re-estimated from the counts at growing intervals.
struct BitModel {
  std::uint32_t zero_prob = 1u << 12, zeros = 1, total = 2, cycle = 4, until_update = 4;
  void update();
};

// A model of `symbols` symbols (2 to 2048): the cumulative distribution, re-estimated from the
// counts at growing intervals, with a lookup table for the decoder where there are more than 16.
class SymbolModel {
 public:
  explicit SymbolModel(std::uint32_t symbols);
  void reset();
  void update();

  std::uint32_t symbols, last, table_shift = 0, total = 0, cycle = 0, until_update = 0;
  std::vector<std::uint32_t> distribution, counts, table;  // table: decoder lookup (empty: none)
};

class Decoder {
 public:
  // Starts decoding the bytes [data, data + size).
  Decoder(const std::uint8_t* data, std::size_t size);
  std::uint32_t bit(BitModel& m);
  std::uint32_t symbol(SymbolModel& m);
  std::uint32_t raw_bits(std::uint32_t bits);  // 1 to 32 bits, uniformly coded
  std::uint32_t raw_u32() { return raw_bits(32); }
  // Bytes consumed so far (reads past the end count too).
  std::size_t position() const { return at_; }

 private:
  // Past the end, zeros, as many as the initial load takes (a layer with no bytes is read so).
  static constexpr std::size_t kPastEnd = 4;
  std::uint8_t next_byte() {
    if (at_ < size_) return data_[at_++];
    if (++at_ > size_ + kPastEnd) throw CorruptStream("the coded data runs past its end");
    return 0;
  }
  void renormalize();
  const std::uint8_t* data_;
  std::size_t size_, at_ = 0;
  std::uint32_t value_ = 0, length_ = 0xFFFFFFFFu;
};

class Encoder {
 public:
  void bit(BitModel& m, std::uint32_t bit);
  void symbol(SymbolModel& m, std::uint32_t sym);
  void raw_bits(std::uint32_t bits, std::uint32_t value);  // 1 to 32 bits
  void raw_u32(std::uint32_t value) { raw_bits(32, value); }
  // Ends the stream: exactly the bytes the decoder reads (readers that go from chunk to chunk
  // without the chunk table depend on it).
  std::vector<std::uint8_t>& finish();
  const std::vector<std::uint8_t>& bytes() const { return out_; }

 private:
  void add(std::uint32_t x);  // base += x, with the carry into the bytes written
  void renormalize();
  std::vector<std::uint8_t> out_;
  std::uint32_t base_ = 0, length_ = 0xFFFFFFFFu;
};

// A symbol model made on first use: most of an integer coder's contexts and bit lengths never
// occur in a chunk, and a fresh model is a reset one, so coders cannot tell the difference.
class LazySymbolModel {
 public:
  explicit LazySymbolModel(std::uint32_t symbols) : symbols_(symbols) {}
  SymbolModel& get() {
    if (!model_) model_.emplace(symbols_);
    return *model_;
  }
  void reset() {
    if (model_) model_->reset();
  }

 private:
  std::uint32_t symbols_;
  std::optional<SymbolModel> model_;
};

// A signed difference from a prediction, coded as its bit length k (one symbol model per context)
// then its value within [-(2^k - 1), 2^k] (a symbol model per k for the high bits, raw low bits).
class IntegerDecoder {  // (and encoder: the models are the same)
 public:
  // Differences of `bits` bits (32: any), `contexts` contexts, at most bits_high high bits modelled.
  IntegerDecoder(std::uint32_t bits, std::uint32_t contexts = 1, std::uint32_t bits_high = 8,
                 std::uint32_t range = 0);
  void reset();
  // The value predicted by `pred`, wrapped into the coder's range.
  std::int32_t decode(Decoder& d, std::int32_t pred, std::uint32_t context = 0);
  // Codes `real` against `pred` (the inverse of decode).
  void encode(Encoder& e, std::int32_t pred, std::int32_t real, std::uint32_t context = 0);
  // The bit length of the last difference (the point items use it as context).
  std::uint32_t last_k() const { return k_; }

 private:
  std::int32_t corrector(Decoder& d, std::uint32_t context);
  std::uint32_t bits_high_, corr_bits_ = 32, corr_range_ = 0, k_ = 0;
  std::int32_t corr_min_ = 0, corr_max_ = 0;
  std::vector<LazySymbolModel> k_models_;
  BitModel zero_or_one_;
  std::vector<LazySymbolModel> high_models_;  // index k - 1 for k = 1 .. corr_bits
};

}  // namespace lsproj::io::laz
