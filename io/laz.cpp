#include "io/laz.hpp"

#include "io/laz_codec.hpp"

#include <lsproj/errors.hpp>

#include <algorithm>
#include <array>
#include <cstring>
#include <memory>

namespace lsproj::io::laz {

namespace {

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

std::uint8_t fold(std::int32_t v) {
  return static_cast<std::uint8_t>(v);
}
std::int32_t clamp_byte(std::int32_t v) {
  return v <= 0 ? 0 : v >= 255 ? 255 : v;
}

// The context of a point's (number of returns n, return number r), as LASzip assigns them: one for
// each proper pair r <= n <= 5, the rest of the 8 x 8 table filled with the nearest of them.
constexpr std::uint8_t kReturnContext[8][8] = {
    {15, 14, 13, 12, 11, 10, 9, 8},  {14, 0, 1, 3, 6, 10, 10, 9},   {13, 1, 2, 4, 7, 11, 11, 10},
    {12, 3, 4, 5, 8, 12, 12, 11},    {11, 6, 7, 8, 9, 13, 13, 12},  {10, 10, 11, 12, 13, 14, 14, 13},
    {9, 10, 11, 12, 13, 14, 15, 14}, {8, 9, 10, 11, 12, 13, 14, 15}};

// The median of the last five values added (starting from five zeros), kept sorted.
class Median5 {
 public:
  std::int32_t get() const { return v_[2]; }
  void add(std::int32_t x) {
    // Insert x and drop the oldest extreme alternately from the top and the bottom.
    if (high_) {
      if (x < v_[2]) {
        v_[4] = v_[3];
        v_[3] = v_[2];
        if (x < v_[0]) {
          v_[2] = v_[1];
          v_[1] = v_[0];
          v_[0] = x;
        } else if (x < v_[1]) {
          v_[2] = v_[1];
          v_[1] = x;
        } else {
          v_[2] = x;
        }
      } else {
        if (x < v_[3]) {
          v_[4] = v_[3];
          v_[3] = x;
        } else {
          v_[4] = x;
        }
        high_ = false;
      }
    } else {
      if (v_[2] < x) {
        v_[0] = v_[1];
        v_[1] = v_[2];
        if (v_[4] < x) {
          v_[2] = v_[3];
          v_[3] = v_[4];
          v_[4] = x;
        } else if (v_[3] < x) {
          v_[2] = v_[3];
          v_[3] = x;
        } else {
          v_[2] = x;
        }
      } else {
        if (v_[1] < x) {
          v_[0] = v_[1];
          v_[1] = x;
        } else {
          v_[0] = x;
        }
        high_ = true;
      }
    }
  }

 private:
  std::array<std::int32_t, 5> v_{};
  bool high_ = true;
};

// A symbol model of 256 created when its context first occurs (most of the 256 never do).
class LazyModels {
 public:
  SymbolModel& operator[](std::uint8_t context) {
    auto& m = models_[context];
    if (!m) m = std::make_unique<SymbolModel>(256);
    return *m;
  }

 private:
  std::array<std::unique_ptr<SymbolModel>, 256> models_;
};

}  // namespace

class ItemDecoder {
 public:
  virtual ~ItemDecoder() = default;
  // The chunk's first record's item, raw.
  virtual void start(const std::uint8_t* item) = 0;
  virtual void next(Decoder& d, std::uint8_t* item) = 0;
};

namespace {

// Each item's coding state, the same for its decoder and its encoder: the last values and the
// models, which both sides must create and update alike.
struct Point10State {
  void begin(const std::uint8_t* item) {
    std::memcpy(last_, item, 20);
    last_[12] = last_[13] = 0;  // intensity predicted from the per-context history
  }
  std::uint8_t last_[20] = {};
  std::uint16_t intensity_[16] = {};
  std::int32_t height_[8] = {};
  Median5 dx_[16], dy_[16];
  SymbolModel changed_{64};
  SymbolModel scan_angle_[2] = {SymbolModel(256), SymbolModel(256)};
  LazyModels bit_byte_, classification_, user_data_;
  IntegerDecoder ic_intensity_{16, 4}, ic_source_{16}, ic_dx_{32, 2}, ic_dy_{32, 22}, ic_z_{32, 20};
};

struct GpsTime11State {
  static constexpr std::int32_t kMulti = 500, kMultiMinus = -10;
  static constexpr std::int32_t kUnchanged = kMulti - kMultiMinus + 1, kCodeFull = kMulti - kMultiMinus + 2;
  static constexpr std::uint32_t kTotal = kMulti - kMultiMinus + 6;
  void begin(const std::uint8_t* item) { time_[0] = load_le<std::int64_t>(item); }
  std::int64_t time_[4] = {};
  std::int32_t diff_[4] = {}, extreme_[4] = {};
  std::uint32_t last_ = 0, next_ = 0;
  SymbolModel multi_{kTotal}, zero_diff_{6};
  IntegerDecoder ic_{32, 9};
};

struct Rgb12State {
  void begin(const std::uint8_t* item) {
    for (int c = 0; c < 3; ++c) last_[c] = load_le<std::uint16_t>(item + 2 * c);
  }
  std::uint16_t last_[3] = {};
  SymbolModel used_{128};
  std::vector<SymbolModel> diff_ = std::vector<SymbolModel>(6, SymbolModel(256));
};

struct BytesState {
  explicit BytesState(std::size_t n) : last_(n), models_(n, SymbolModel(256)) {}
  void begin(const std::uint8_t* item) { std::memcpy(last_.data(), item, last_.size()); }
  std::vector<std::uint8_t> last_;
  std::vector<SymbolModel> models_;
};

// POINT10 v2 (20 bytes: x y z, intensity, return bits, classification, scan angle, user data,
// point source): which fields changed, then each from its own context.
class Point10 final : public ItemDecoder, Point10State {
 public:
  void start(const std::uint8_t* item) override { begin(item); }

  void next(Decoder& d, std::uint8_t* item) override {
    const std::uint32_t changed = d.symbol(changed_);
    if (changed & 32) last_[14] = static_cast<std::uint8_t>(d.symbol(bit_byte_[last_[14]]));
    const std::uint32_t r = last_[14] & 7, n = (last_[14] >> 3) & 7;
    const std::uint32_t m = kReturnContext[n][r], l = n > r ? n - r : r - n;
    if (changed) {
      if (changed & 16) {
        intensity_[m] = static_cast<std::uint16_t>(ic_intensity_.decode(d, intensity_[m], m < 3 ? m : 3));
      }
      store_le<std::uint16_t>(last_ + 12, intensity_[m]);
      if (changed & 8) last_[15] = static_cast<std::uint8_t>(d.symbol(classification_[last_[15]]));
      if (changed & 4)
        last_[16] = fold(static_cast<std::int32_t>(d.symbol(scan_angle_[(last_[14] >> 6) & 1])) + last_[16]);
      if (changed & 2) last_[17] = static_cast<std::uint8_t>(d.symbol(user_data_[last_[17]]));
      if (changed & 1)
        store_le<std::uint16_t>(
            last_ + 18, static_cast<std::uint16_t>(ic_source_.decode(d, load_le<std::uint16_t>(last_ + 18))));
    }
    const std::uint32_t single = n == 1;
    const std::int32_t dx = ic_dx_.decode(d, dx_[m].get(), single);
    store_le<std::uint32_t>(last_, load_le<std::uint32_t>(last_) + static_cast<std::uint32_t>(dx));
    dx_[m].add(dx);
    std::uint32_t k = ic_dx_.last_k();
    const std::int32_t dy = ic_dy_.decode(d, dy_[m].get(), single + (k < 20 ? k & ~1u : 20));
    store_le<std::uint32_t>(last_ + 4, load_le<std::uint32_t>(last_ + 4) + static_cast<std::uint32_t>(dy));
    dy_[m].add(dy);
    k = (ic_dx_.last_k() + ic_dy_.last_k()) / 2;
    height_[l] = ic_z_.decode(d, height_[l], single + (k < 18 ? k & ~1u : 18));
    store_le<std::int32_t>(last_ + 8, height_[l]);
    std::memcpy(item, last_, 20);
  }
};

// GPSTIME11 v2 (a double): four sequences of times, each predicted from its last difference times
// a small multiple, or coded whole.
class GpsTime11 final : public ItemDecoder, GpsTime11State {
 public:
  void start(const std::uint8_t* item) override { begin(item); }

  void next(Decoder& d, std::uint8_t* item) override {
    for (;;) {  // a switch to another sequence decodes again
      if (diff_[last_] == 0) {
        const std::uint32_t multi = d.symbol(zero_diff_);
        if (multi == 1) {
          diff_[last_] = ic_.decode(d, 0, 0);
          time_[last_] += diff_[last_];
          extreme_[last_] = 0;
        } else if (multi == 2) {
          code_full(d);
        } else if (multi > 2) {
          last_ = (last_ + multi - 2) & 3;
          continue;
        }
      } else {
        const std::int32_t multi = static_cast<std::int32_t>(d.symbol(multi_));
        if (multi == 1) {
          time_[last_] += ic_.decode(d, diff_[last_], 1);
          extreme_[last_] = 0;
        } else if (multi < kUnchanged) {
          time_[last_] += scaled_difference(d, multi);
        } else if (multi == kCodeFull) {
          code_full(d);
        } else if (multi > kCodeFull) {
          last_ = (last_ + static_cast<std::uint32_t>(multi - kCodeFull)) & 3;
          continue;
        }
      }
      break;
    }
    store_le<std::int64_t>(item, time_[last_]);
  }

 private:
  // The difference predicted as `multi` times the sequence's last one (0 and the extremes adopt
  // a new difference after more than three in a row).
  std::int32_t scaled_difference(Decoder& d, std::int32_t multi) {
    const std::int32_t last = diff_[last_];
    const auto wrapped = [](std::int64_t v) {
      return static_cast<std::int32_t>(static_cast<std::uint32_t>(v));
    };
    std::int32_t diff;
    bool extreme = false;
    if (multi == 0) {
      diff = ic_.decode(d, 0, 7);
      extreme = true;
    } else if (multi < kMulti) {
      diff = ic_.decode(d, wrapped(std::int64_t{multi} * last), multi < 10 ? 2 : 3);
    } else if (multi == kMulti) {
      diff = ic_.decode(d, wrapped(std::int64_t{kMulti} * last), 4);
      extreme = true;
    } else {
      const std::int32_t minus = kMulti - multi;
      if (minus > kMultiMinus) {
        diff = ic_.decode(d, wrapped(std::int64_t{minus} * last), 5);
      } else {
        diff = ic_.decode(d, wrapped(std::int64_t{kMultiMinus} * last), 6);
        extreme = true;
      }
    }
    if (extreme && ++extreme_[last_] > 3) {
      diff_[last_] = diff;
      extreme_[last_] = 0;
    }
    return diff;
  }

  // A new sequence: its high 32 bits predicted from the current one's, the low 32 raw.
  void code_full(Decoder& d) {
    next_ = (next_ + 1) & 3;
    const std::uint64_t high = static_cast<std::uint32_t>(
        ic_.decode(d, static_cast<std::int32_t>(static_cast<std::uint64_t>(time_[last_]) >> 32), 8));
    time_[next_] = static_cast<std::int64_t>((high << 32) | d.raw_u32());
    last_ = next_;
    diff_[last_] = 0;
    extreme_[last_] = 0;
  }
};

// RGB12 v2 (three u16): which bytes changed, the low and high bytes of green and blue predicted
// from red's change.
class Rgb12 final : public ItemDecoder, Rgb12State {
 public:
  void start(const std::uint8_t* item) override { begin(item); }

  void next(Decoder& d, std::uint8_t* item) override {
    const std::uint32_t sym = d.symbol(used_);
    std::uint16_t out[3];
    const auto byte_of = [&](int model, std::int32_t predicted) {
      return static_cast<std::uint16_t>(fold(static_cast<std::int32_t>(d.symbol(diff_[model])) + predicted));
    };
    out[0] = (sym & 1) ? byte_of(0, last_[0] & 0xFF) : (last_[0] & 0xFF);
    out[0] |= (sym & 2) ? static_cast<std::uint16_t>(byte_of(1, last_[0] >> 8) << 8) : (last_[0] & 0xFF00);
    if (sym & 64) {
      std::int32_t diff = (out[0] & 0xFF) - (last_[0] & 0xFF);
      out[1] = (sym & 4) ? byte_of(2, clamp_byte(diff + (last_[1] & 0xFF))) : (last_[1] & 0xFF);
      if (sym & 16) {
        diff = (diff + ((out[1] & 0xFF) - (last_[1] & 0xFF))) / 2;
        out[2] = byte_of(4, clamp_byte(diff + (last_[2] & 0xFF)));
      } else {
        out[2] = last_[2] & 0xFF;
      }
      diff = (out[0] >> 8) - (last_[0] >> 8);
      out[1] |= (sym & 8) ? static_cast<std::uint16_t>(byte_of(3, clamp_byte(diff + (last_[1] >> 8))) << 8)
                          : (last_[1] & 0xFF00);
      if (sym & 32) {
        diff = (diff + ((out[1] >> 8) - (last_[1] >> 8))) / 2;
        out[2] |= static_cast<std::uint16_t>(byte_of(5, clamp_byte(diff + (last_[2] >> 8))) << 8);
      } else {
        out[2] |= last_[2] & 0xFF00;
      }
    } else {  // grey: green and blue are red
      out[1] = out[2] = out[0];
    }
    for (int c = 0; c < 3; ++c) {
      last_[c] = out[c];
      store_le<std::uint16_t>(item + 2 * c, out[c]);
    }
  }
};

// BYTE v2 (extra bytes): each byte's difference from the last record's, a model per byte.
class Bytes final : public ItemDecoder, BytesState {
 public:
  explicit Bytes(std::size_t n) : BytesState(n) {}
  void start(const std::uint8_t* item) override { begin(item); }
  void next(Decoder& d, std::uint8_t* item) override {
    for (std::size_t i = 0; i < last_.size(); ++i)
      item[i] = last_[i] = fold(last_[i] + static_cast<std::int32_t>(d.symbol(models_[i])));
  }
};

std::unique_ptr<ItemDecoder> item_decoder(const Item& item) {
  switch (item.type) {
    case kPoint10:
      return std::make_unique<Point10>();
    case kGpsTime11:
      return std::make_unique<GpsTime11>();
    case kRgb12:
      return std::make_unique<Rgb12>();
    default:
      return std::make_unique<Bytes>(item.size);
  }
}

}  // namespace

class ItemEncoder {
 public:
  virtual ~ItemEncoder() = default;
  virtual void start(const std::uint8_t* item) = 0;
  virtual void next(Encoder& e, const std::uint8_t* item) = 0;
};

namespace {

// The encoders mirror the decoders above, on the same states.
class Point10Encoder final : public ItemEncoder, Point10State {
 public:
  void start(const std::uint8_t* item) override { begin(item); }

  void next(Encoder& e, const std::uint8_t* item) override {
    const std::uint32_t r = item[14] & 7, n = (item[14] >> 3) & 7;
    const std::uint32_t m = kReturnContext[n][r], l = n > r ? n - r : r - n;
    const std::uint16_t intensity = load_le<std::uint16_t>(item + 12);
    const std::uint16_t source = load_le<std::uint16_t>(item + 18),
                        last_source = load_le<std::uint16_t>(last_ + 18);
    const std::uint32_t changed =
        (std::uint32_t{last_[14] != item[14]} << 5) | (std::uint32_t{intensity_[m] != intensity} << 4) |
        (std::uint32_t{last_[15] != item[15]} << 3) | (std::uint32_t{last_[16] != item[16]} << 2) |
        (std::uint32_t{last_[17] != item[17]} << 1) | std::uint32_t{last_source != source};
    e.symbol(changed_, changed);
    if (changed & 32) e.symbol(bit_byte_[last_[14]], item[14]);
    if (changed & 16) {
      ic_intensity_.encode(e, intensity_[m], intensity, m < 3 ? m : 3);
      intensity_[m] = intensity;
    }
    if (changed & 8) e.symbol(classification_[last_[15]], item[15]);
    if (changed & 4) e.symbol(scan_angle_[(item[14] >> 6) & 1], fold(item[16] - last_[16]));
    if (changed & 2) e.symbol(user_data_[last_[17]], item[17]);
    if (changed & 1) ic_source_.encode(e, last_source, source);
    const std::uint32_t single = n == 1;
    const auto delta = [&](int at) {
      return static_cast<std::int32_t>(load_le<std::uint32_t>(item + at) -
                                       load_le<std::uint32_t>(last_ + at));
    };
    const std::int32_t dx = delta(0);
    ic_dx_.encode(e, dx_[m].get(), dx, single);
    dx_[m].add(dx);
    std::uint32_t k = ic_dx_.last_k();
    const std::int32_t dy = delta(4);
    ic_dy_.encode(e, dy_[m].get(), dy, single + (k < 20 ? k & ~1u : 20));
    dy_[m].add(dy);
    k = (ic_dx_.last_k() + ic_dy_.last_k()) / 2;
    const std::int32_t z = load_le<std::int32_t>(item + 8);
    ic_z_.encode(e, height_[l], z, single + (k < 18 ? k & ~1u : 18));
    height_[l] = z;
    std::memcpy(last_, item, 20);
  }
};

class GpsTime11Encoder final : public ItemEncoder, GpsTime11State {
 public:
  void start(const std::uint8_t* item) override { begin(item); }

  void next(Encoder& e, const std::uint8_t* item) override {
    const std::int64_t t = load_le<std::int64_t>(item);
    for (;;) {  // a switch to another sequence codes again
      const bool zero_diff = diff_[last_] == 0;
      if (t == time_[last_]) {
        e.symbol(zero_diff ? zero_diff_ : multi_, zero_diff ? 0 : kUnchanged);
        return;
      }
      const std::int64_t d64 =
          static_cast<std::int64_t>(static_cast<std::uint64_t>(t) - static_cast<std::uint64_t>(time_[last_]));
      if (d64 == static_cast<std::int32_t>(d64)) {
        const std::int32_t d = static_cast<std::int32_t>(d64);
        if (zero_diff) {
          e.symbol(zero_diff_, 1);
          ic_.encode(e, 0, d, 0);
          diff_[last_] = d;
          extreme_[last_] = 0;
        } else {
          code_multiple(e, d);
        }
        time_[last_] = t;
        return;
      }
      // Too far for 32 bits: another sequence within reach, else a new one coded whole.
      std::uint32_t other = 1;
      for (; other < 4; ++other) {
        const std::uint32_t s = (last_ + other) & 3;
        const std::int64_t o =
            static_cast<std::int64_t>(static_cast<std::uint64_t>(t) - static_cast<std::uint64_t>(time_[s]));
        if (o == static_cast<std::int32_t>(o)) break;
      }
      if (other < 4) {
        e.symbol(zero_diff ? zero_diff_ : multi_, zero_diff ? other + 2 : kCodeFull + other);
        last_ = (last_ + other) & 3;
        continue;
      }
      e.symbol(zero_diff ? zero_diff_ : multi_, zero_diff ? 2 : kCodeFull);
      next_ = (next_ + 1) & 3;
      ic_.encode(e, static_cast<std::int32_t>(static_cast<std::uint64_t>(time_[last_]) >> 32),
                 static_cast<std::int32_t>(static_cast<std::uint64_t>(t) >> 32), 8);
      e.raw_u32(static_cast<std::uint32_t>(static_cast<std::uint64_t>(t)));
      last_ = next_;
      time_[last_] = t;
      diff_[last_] = 0;
      extreme_[last_] = 0;
      return;
    }
  }

 private:
  // The difference as a multiple of the sequence's last one: the decoder's scaled_difference.
  void code_multiple(Encoder& e, std::int32_t d) {
    const std::int32_t last = diff_[last_];
    const auto wrapped = [](std::int64_t v) {
      return static_cast<std::int32_t>(static_cast<std::uint32_t>(v));
    };
    const float ratio = std::clamp(static_cast<float>(d) / static_cast<float>(last), -1.0e9f, 1.0e9f);
    const std::int32_t multi = static_cast<std::int32_t>(ratio >= 0 ? ratio + 0.5f : ratio - 0.5f);
    bool extreme = false;
    if (multi == 1) {
      e.symbol(multi_, 1);
      ic_.encode(e, last, d, 1);
      extreme_[last_] = 0;
      return;
    }
    if (multi > 0) {
      if (multi < kMulti) {
        e.symbol(multi_, static_cast<std::uint32_t>(multi));
        ic_.encode(e, wrapped(std::int64_t{multi} * last), d, multi < 10 ? 2 : 3);
      } else {
        e.symbol(multi_, kMulti);
        ic_.encode(e, wrapped(std::int64_t{kMulti} * last), d, 4);
        extreme = true;
      }
    } else if (multi < 0) {
      if (multi > kMultiMinus) {
        e.symbol(multi_, static_cast<std::uint32_t>(kMulti - multi));
        ic_.encode(e, wrapped(std::int64_t{multi} * last), d, 5);
      } else {
        e.symbol(multi_, static_cast<std::uint32_t>(kMulti - kMultiMinus));
        ic_.encode(e, wrapped(std::int64_t{kMultiMinus} * last), d, 6);
        extreme = true;
      }
    } else {
      e.symbol(multi_, 0);
      ic_.encode(e, 0, d, 7);
      extreme = true;
    }
    if (extreme && ++extreme_[last_] > 3) {
      diff_[last_] = d;
      extreme_[last_] = 0;
    }
  }
};

class Rgb12Encoder final : public ItemEncoder, Rgb12State {
 public:
  void start(const std::uint8_t* item) override { begin(item); }

  void next(Encoder& e, const std::uint8_t* item) override {
    std::uint16_t v[3];
    for (int c = 0; c < 3; ++c) v[c] = load_le<std::uint16_t>(item + 2 * c);
    const auto lo = [](std::uint16_t x) { return static_cast<std::int32_t>(x & 0xFF); };
    const auto hi = [](std::uint16_t x) { return static_cast<std::int32_t>(x >> 8); };
    std::uint32_t sym = 0;
    for (int c = 0; c < 3; ++c) {
      sym |= std::uint32_t{lo(v[c]) != lo(last_[c])} << (2 * c);
      sym |= std::uint32_t{hi(v[c]) != hi(last_[c])} << (2 * c + 1);
    }
    sym |= std::uint32_t{v[0] != v[1] || v[0] != v[2]} << 6;
    e.symbol(used_, sym);
    std::int32_t diff_lo = lo(v[0]) - lo(last_[0]), diff_hi = hi(v[0]) - hi(last_[0]);
    if (sym & 1) e.symbol(diff_[0], fold(diff_lo));
    if (sym & 2) e.symbol(diff_[1], fold(diff_hi));
    if (sym & 64) {
      if (sym & 4) e.symbol(diff_[2], fold(lo(v[1]) - clamp_byte(diff_lo + lo(last_[1]))));
      if (sym & 16) {
        diff_lo = (diff_lo + lo(v[1]) - lo(last_[1])) / 2;
        e.symbol(diff_[4], fold(lo(v[2]) - clamp_byte(diff_lo + lo(last_[2]))));
      }
      if (sym & 8) e.symbol(diff_[3], fold(hi(v[1]) - clamp_byte(diff_hi + hi(last_[1]))));
      if (sym & 32) {
        diff_hi = (diff_hi + hi(v[1]) - hi(last_[1])) / 2;
        e.symbol(diff_[5], fold(hi(v[2]) - clamp_byte(diff_hi + hi(last_[2]))));
      }
    }
    for (int c = 0; c < 3; ++c) last_[c] = v[c];
  }
};

class BytesEncoder final : public ItemEncoder, BytesState {
 public:
  explicit BytesEncoder(std::size_t n) : BytesState(n) {}
  void start(const std::uint8_t* item) override { begin(item); }
  void next(Encoder& e, const std::uint8_t* item) override {
    for (std::size_t i = 0; i < last_.size(); ++i) {
      e.symbol(models_[i], fold(item[i] - last_[i]));
      last_[i] = item[i];
    }
  }
};

std::unique_ptr<ItemEncoder> item_encoder(const Item& item) {
  switch (item.type) {
    case kPoint10:
      return std::make_unique<Point10Encoder>();
    case kGpsTime11:
      return std::make_unique<GpsTime11Encoder>();
    case kRgb12:
      return std::make_unique<Rgb12Encoder>();
    default:
      return std::make_unique<BytesEncoder>(item.size);
  }
}

}  // namespace

Vlr parse_vlr(const std::uint8_t* p, std::size_t n, const std::string& file, std::uint64_t at) {
  const auto bad = [&](const std::string& what) {
    return InputError(file, "byte " + std::to_string(at), "LASzip VLR: " + what);
  };
  if (n < 34) throw bad("too short (" + std::to_string(n) + " bytes)");
  Vlr v;
  v.compressor = load_le<std::uint16_t>(p);
  v.coder = load_le<std::uint16_t>(p + 2);
  v.chunk_size = load_le<std::uint32_t>(p + 12);
  const std::uint16_t items = load_le<std::uint16_t>(p + 32);
  if (n < 34 + 6 * std::size_t{items}) throw bad("its " + std::to_string(items) + " items run past it");
  if (v.coder != 0) throw bad("unknown coder " + std::to_string(v.coder));
  if (v.compressor == 3)
    throw bad("layered chunks (point formats 6-10, LAZ 1.4) are not decoded yet; formats 0-3 are");
  if (v.compressor != 2)
    throw bad("compressor " + std::to_string(v.compressor) + " is not supported (2, chunked, is)");
  if (v.chunk_size == 0) throw bad("chunk size 0");
  for (std::uint16_t i = 0; i < items; ++i) {
    const std::uint8_t* q = p + 34 + 6 * i;
    const Item it{load_le<std::uint16_t>(q), load_le<std::uint16_t>(q + 2), load_le<std::uint16_t>(q + 4)};
    const bool known = (it.type == kPoint10 && it.size == 20) || (it.type == kGpsTime11 && it.size == 8) ||
                       (it.type == kRgb12 && it.size == 6) || (it.type == kByte && it.size > 0);
    if (!known)
      throw bad("item type " + std::to_string(it.type) + " of " + std::to_string(it.size) +
                " bytes is not supported");
    if (it.version != 2)
      throw bad("item type " + std::to_string(it.type) + " version " + std::to_string(it.version) +
                " is not supported (version 2 is)");
    v.items.push_back(it);
  }
  if (v.items.empty() || v.items[0].type != kPoint10) throw bad("the first item is not POINT10");
  return v;
}

std::vector<Chunk> decode_chunk_table(const std::uint8_t* p, std::size_t n, std::uint32_t count,
                                      bool variable) {
  std::vector<Chunk> chunks(count);
  Decoder d(p, n);
  IntegerDecoder ic(32, 2);
  std::int32_t points = 0, bytes = 0;
  for (auto& c : chunks) {
    if (variable) points = ic.decode(d, points, 0);
    bytes = ic.decode(d, bytes, 1);
    c.points = static_cast<std::uint32_t>(points);
    c.bytes = static_cast<std::uint32_t>(bytes);
  }
  return chunks;
}

ChunkReader::ChunkReader(const Vlr& vlr, std::vector<std::uint8_t> bytes)
    : vlr_(&vlr), bytes_(std::move(bytes)) {
  for (const Item& it : vlr.items) record_bytes_ += it.size;
}
ChunkReader::~ChunkReader() = default;
ChunkReader::ChunkReader(ChunkReader&&) noexcept = default;
ChunkReader& ChunkReader::operator=(ChunkReader&&) noexcept = default;

void ChunkReader::read(std::size_t count, std::uint8_t* records) {
  if (count == 0) return;
  if (!started_) {  // the first record is stored raw; the arithmetic-coded rest follows it
    std::memset(records, 0, record_bytes_);
    std::memcpy(records, bytes_.data(), std::min(record_bytes_, bytes_.size()));
    std::size_t at = 0;
    for (const Item& it : vlr_->items) {
      items_.push_back(item_decoder(it));
      items_.back()->start(records + at);
      at += it.size;
    }
    const std::size_t raw = std::min(record_bytes_, bytes_.size());
    decoder_ = std::make_unique<Decoder>(bytes_.data() + raw, bytes_.size() - raw);
    started_ = true;
    records += record_bytes_;
    --count;
  }
  for (std::size_t r = 0; r < count; ++r, records += record_bytes_) {
    std::size_t at = 0;
    for (std::size_t i = 0; i < items_.size(); ++i) {
      items_[i]->next(*decoder_, records + at);
      at += vlr_->items[i].size;
    }
  }
}

ChunkWriter::ChunkWriter(const Vlr& vlr) : vlr_(&vlr), encoder_(std::make_unique<Encoder>()) {
  for (const Item& it : vlr.items) {
    record_bytes_ += it.size;
    items_.push_back(item_encoder(it));
  }
}
ChunkWriter::~ChunkWriter() = default;

void ChunkWriter::write(const std::uint8_t* record) {
  std::size_t at = 0;
  if (points_++ == 0) {  // raw, and the items' starting state
    first_.assign(record, record + record_bytes_);
    for (std::size_t i = 0; i < items_.size(); ++i) {
      items_[i]->start(record + at);
      at += vlr_->items[i].size;
    }
    return;
  }
  for (std::size_t i = 0; i < items_.size(); ++i) {
    items_[i]->next(*encoder_, record + at);
    at += vlr_->items[i].size;
  }
}

std::vector<std::uint8_t> ChunkWriter::finish() {
  // The coded stream is closed even after a single point: readers start their decoder there.
  std::vector<std::uint8_t> out = std::move(first_);
  const std::vector<std::uint8_t>& coded = encoder_->finish();
  out.insert(out.end(), coded.begin(), coded.end());
  return out;
}

std::vector<std::uint8_t> encode_chunk_table(const std::vector<Chunk>& chunks, bool variable) {
  Encoder e;
  IntegerDecoder ic(32, 2);
  std::int32_t points = 0, bytes = 0;
  for (const Chunk& c : chunks) {
    if (variable) {
      ic.encode(e, points, static_cast<std::int32_t>(c.points), 0);
      points = static_cast<std::int32_t>(c.points);
    }
    ic.encode(e, bytes, static_cast<std::int32_t>(c.bytes), 1);
    bytes = static_cast<std::int32_t>(c.bytes);
  }
  return e.finish();
}

}  // namespace lsproj::io::laz
