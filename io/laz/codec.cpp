#include "io/laz/codec.hpp"

#include <algorithm>

namespace lsproj::io::laz {

namespace {

constexpr std::uint32_t kMinLength = 1u << 24;  // renormalise below this interval length
constexpr std::uint32_t kBitShift = 13, kBitMaxCount = 1u << 13;
constexpr std::uint32_t kSymbolShift = 15, kSymbolMaxCount = 1u << 15;

}  // namespace

void BitModel::update() {
  total += cycle;
  if (total > kBitMaxCount) {  // halve the counts: the model keeps adapting
    total = (total + 1) >> 1;
    zeros = (zeros + 1) >> 1;
    if (zeros == total) ++total;
  }
  zero_prob = (zeros * (0x80000000u / total)) >> (31 - kBitShift);
  cycle = std::min<std::uint32_t>((5 * cycle) >> 2, 64);
  until_update = cycle;
}

SymbolModel::SymbolModel(std::uint32_t n) : symbols(n), last(n - 1), distribution(n), counts(n) {
  if (n > 16) {
    std::uint32_t table_bits = 3;
    while (n > (1u << (table_bits + 2))) ++table_bits;
    table.resize((std::size_t{1} << table_bits) + 2);
    table_shift = kSymbolShift - table_bits;
  }
  reset();
}

void SymbolModel::reset() {
  std::fill(counts.begin(), counts.end(), 1u);
  total = 0;
  cycle = symbols;
  update();
  until_update = cycle = (symbols + 6) >> 1;
}

void SymbolModel::update() {
  total += cycle;
  if (total > kSymbolMaxCount) {
    total = 0;
    for (auto& c : counts) total += (c = (c + 1) >> 1);
  }
  const std::uint32_t scale = 0x80000000u / total;
  std::uint32_t sum = 0, s = 0;
  const std::uint32_t table_size = table.empty() ? 0 : static_cast<std::uint32_t>(table.size() - 2);
  for (std::uint32_t k = 0; k < symbols; ++k) {
    distribution[k] = (scale * sum) >> (31 - kSymbolShift);
    sum += counts[k];
    if (!table.empty()) {
      const std::uint32_t w = distribution[k] >> table_shift;
      while (s < w) table[++s] = k - 1;
    }
  }
  if (!table.empty()) {
    table[0] = 0;
    while (s <= table_size) table[++s] = symbols - 1;
  }
  cycle = std::min((5 * cycle) >> 2, (symbols + 6) << 3);
  until_update = cycle;
}

Decoder::Decoder(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {
  for (int i = 0; i < 4; ++i) value_ = (value_ << 8) | next_byte();
  // An encoder's code value lies below base + length = 2^32 - 1: the one state it cannot write.
  if (value_ >= length_) throw CorruptStream("the coder's initial state is impossible");
}

void Decoder::renormalize() {
  do {
    value_ = (value_ << 8) | next_byte();
  } while ((length_ <<= 8) < kMinLength);
}

std::uint32_t Decoder::bit(BitModel& m) {
  const std::uint32_t x = m.zero_prob * (length_ >> kBitShift);
  const std::uint32_t sym = value_ >= x;
  if (sym == 0) {
    length_ = x;
    ++m.zeros;
  } else {
    value_ -= x;
    length_ -= x;
  }
  if (length_ < kMinLength) renormalize();
  if (--m.until_update == 0) m.update();
  return sym;
}

std::uint32_t Decoder::symbol(SymbolModel& m) {
  std::uint32_t sym, x, y = length_;
  if (!m.table.empty()) {  // the table narrows the search, a bisection finishes it
    const std::uint32_t dv = value_ / (length_ >>= kSymbolShift);
    const std::uint32_t t = dv >> m.table_shift;
    // value < length makes dv < 2^15 + 2^15 / (length >> 15) and so t + 1 < the table's size; the
    // check costs a compare and keeps a broken invariant from reading out of bounds.
    if (t + 1 >= m.table.size()) throw CorruptStream("the coder's state lies outside its model");
    sym = m.table[t];
    std::uint32_t n = m.table[t + 1] + 1;
    while (n > sym + 1) {
      const std::uint32_t k = (sym + n) >> 1;
      if (m.distribution[k] > dv)
        n = k;
      else
        sym = k;
    }
    x = m.distribution[sym] * length_;
    if (sym != m.last) y = m.distribution[sym + 1] * length_;
  } else {  // bisection on the products alone
    x = sym = 0;
    length_ >>= kSymbolShift;
    std::uint32_t n = m.symbols, k = n >> 1;
    do {
      const std::uint32_t z = length_ * m.distribution[k];
      if (z > value_) {
        n = k;
        y = z;
      } else {
        sym = k;
        x = z;
      }
    } while ((k = (sym + n) >> 1) != sym);
  }
  value_ -= x;
  length_ = y - x;
  if (length_ < kMinLength) renormalize();
  ++m.counts[sym];
  if (--m.until_update == 0) m.update();
  return sym;
}

std::uint32_t Decoder::raw_bits(std::uint32_t bits) {
  if (bits > 19) {  // the low 16 bits first, then the rest
    const std::uint32_t low = raw_bits(16);
    return (raw_bits(bits - 16) << 16) | low;
  }
  const std::uint32_t sym = value_ / (length_ >>= bits);
  if (sym >> bits) throw CorruptStream("a raw value lies outside its bits");  // never encoded
  value_ -= length_ * sym;
  if (length_ < kMinLength) renormalize();
  return sym;
}

IntegerDecoder::IntegerDecoder(std::uint32_t bits, std::uint32_t contexts, std::uint32_t bits_high,
                               std::uint32_t range)
    : bits_high_(bits_high) {
  if (range) {
    corr_bits_ = 0;
    for (std::uint32_t r = range; r; r >>= 1) ++corr_bits_;
    corr_range_ = range;
    if (corr_range_ == (1u << (corr_bits_ - 1))) --corr_bits_;
    corr_min_ = -static_cast<std::int32_t>(corr_range_ / 2);
    corr_max_ = static_cast<std::int32_t>(static_cast<std::int64_t>(corr_min_) + corr_range_ - 1);
  } else if (bits && bits < 32) {
    corr_bits_ = bits;
    corr_range_ = 1u << bits;
    corr_min_ = -static_cast<std::int32_t>(corr_range_ / 2);
    corr_max_ = static_cast<std::int32_t>(static_cast<std::int64_t>(corr_min_) + corr_range_ - 1);
  } else {
    corr_bits_ = 32;
    corr_range_ = 0;
    corr_min_ = INT32_MIN;
    corr_max_ = INT32_MAX;
  }
  k_models_.assign(contexts, LazySymbolModel(corr_bits_ + 1));
  for (std::uint32_t i = 1; i <= corr_bits_; ++i)
    high_models_.emplace_back(i <= bits_high_ ? 1u << i : 1u << bits_high_);
}

void IntegerDecoder::reset() {
  for (auto& m : k_models_) m.reset();
  zero_or_one_ = BitModel{};
  for (auto& m : high_models_) m.reset();
}

std::int32_t IntegerDecoder::corrector(Decoder& d, std::uint32_t context) {
  k_ = d.symbol(k_models_[context].get());
  if (k_ == 0) return static_cast<std::int32_t>(d.bit(zero_or_one_));  // 0 or 1
  std::int64_t c;
  if (k_ <= bits_high_) {
    c = d.symbol(high_models_[k_ - 1].get());
  } else {  // the high bits modelled, the low ones raw
    const std::uint32_t low_bits = k_ - bits_high_;
    c = (static_cast<std::int64_t>(d.symbol(high_models_[k_ - 1].get())) << low_bits) | d.raw_bits(low_bits);
  }
  // [0, 2^(k-1)) holds the negatives -(2^k - 1) .. -2^(k-1); the rest 2^(k-1) + 1 .. 2^k.
  if (c >= (std::int64_t{1} << (k_ - 1)))
    c += 1;
  else
    c -= (std::int64_t{1} << k_) - 1;
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(c));
}

std::int32_t IntegerDecoder::decode(Decoder& d, std::int32_t pred, std::uint32_t context) {
  const std::int32_t c = corrector(d, context);
  if (corr_range_ == 0)  // 32 bits: wraps
    return static_cast<std::int32_t>(static_cast<std::uint32_t>(pred) + static_cast<std::uint32_t>(c));
  std::int64_t real = static_cast<std::int64_t>(pred) + c;
  if (real < 0)
    real += corr_range_;
  else if (real >= static_cast<std::int64_t>(corr_range_))
    real -= corr_range_;
  return static_cast<std::int32_t>(real);
}

void Encoder::add(std::uint32_t x) {
  const std::uint32_t before = base_;
  base_ += x;
  if (base_ < before)  // carry into the bytes already written
    for (auto it = out_.rbegin(); it != out_.rend(); ++it)
      if (++*it != 0) break;
}

void Encoder::renormalize() {
  do {
    out_.push_back(static_cast<std::uint8_t>(base_ >> 24));
    base_ <<= 8;
  } while ((length_ <<= 8) < kMinLength);
}

void Encoder::bit(BitModel& m, std::uint32_t bit) {
  const std::uint32_t x = m.zero_prob * (length_ >> kBitShift);
  if (bit == 0) {
    length_ = x;
    ++m.zeros;
  } else {
    add(x);
    length_ -= x;
  }
  if (length_ < kMinLength) renormalize();
  if (--m.until_update == 0) m.update();
}

void Encoder::symbol(SymbolModel& m, std::uint32_t sym) {
  if (sym > m.last)
    throw std::logic_error("LAZ encoder: symbol " + std::to_string(sym) + " outside its model");
  if (sym == m.last) {
    const std::uint32_t x = m.distribution[sym] * (length_ >> kSymbolShift);
    add(x);
    length_ -= x;
  } else {
    const std::uint32_t x = m.distribution[sym] * (length_ >>= kSymbolShift);
    add(x);
    length_ = m.distribution[sym + 1] * length_ - x;
  }
  if (length_ < kMinLength) renormalize();
  ++m.counts[sym];
  if (--m.until_update == 0) m.update();
}

void Encoder::raw_bits(std::uint32_t bits, std::uint32_t value) {
  if (bits > 19) {  // the low 16 bits first, as the decoder reads them
    raw_bits(16, value & 0xFFFF);
    raw_bits(bits - 16, value >> 16);
    return;
  }
  add(value * (length_ >>= bits));
  if (length_ < kMinLength) renormalize();
}

std::vector<std::uint8_t>& Encoder::finish() {
  // A final interval inside the current one, written out whole (one more byte, or two); then zeros
  // up to what the decoder has read by the stream's last symbol (its four bytes of look-ahead), so
  // that a reader that takes chunks one after another, without the chunk table, stays in step.
  std::size_t zeros = 3;
  if (length_ > 2 * kMinLength) {
    add(kMinLength);
    length_ = kMinLength >> 1;
  } else {
    add(kMinLength >> 1);
    length_ = kMinLength >> 9;
    zeros = 2;
  }
  renormalize();
  out_.insert(out_.end(), zeros, 0);
  return out_;
}

void IntegerDecoder::encode(Encoder& e, std::int32_t pred, std::int32_t real, std::uint32_t context) {
  // The corrector folded into [corr_min, corr_max] (32 bits: the wrapped difference).
  std::int64_t c =
      corr_range_ == 0
          ? static_cast<std::int32_t>(static_cast<std::uint32_t>(real) - static_cast<std::uint32_t>(pred))
          : static_cast<std::int64_t>(real) - pred;
  if (corr_range_ != 0) {
    if (c < corr_min_)
      c += corr_range_;
    else if (c > corr_max_)
      c -= corr_range_;
  }
  // k: the smallest with c in [-(2^k - 1), 2^k].
  std::uint64_t magnitude = c <= 0 ? static_cast<std::uint64_t>(-c) : static_cast<std::uint64_t>(c - 1);
  k_ = 0;
  while (magnitude) {
    magnitude >>= 1;
    ++k_;
  }
  e.symbol(k_models_[context].get(), k_);
  if (k_ == 0) {
    e.bit(zero_or_one_, static_cast<std::uint32_t>(c));
    return;
  }
  const std::uint64_t v = static_cast<std::uint64_t>(c < 0 ? c + ((std::int64_t{1} << k_) - 1) : c - 1);
  if (k_ <= bits_high_) {
    e.symbol(high_models_[k_ - 1].get(), static_cast<std::uint32_t>(v));
  } else {
    const std::uint32_t low_bits = k_ - bits_high_;
    e.symbol(high_models_[k_ - 1].get(), static_cast<std::uint32_t>(v >> low_bits));
    e.raw_bits(low_bits, static_cast<std::uint32_t>(v & ((std::uint64_t{1} << low_bits) - 1)));
  }
}

}  // namespace lsproj::io::laz
