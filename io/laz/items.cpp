#include "io/laz/items.hpp"

#include <algorithm>

namespace lsproj::io::laz {

void Median5::add(std::int32_t x) {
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

// ---- GPS time ----
// Symbols of the zero-difference model: [unchanged (v2)], a 32-bit difference, a new sequence,
// then a switch to sequence last + 1, 2, 3. Of the multiple model: 0..kMulti-kMultiMinus the
// multiples, [unchanged (v2)], a new sequence, then the three switches.

GpsTimeCoder::GpsTimeCoder(bool layered)
    : off_(layered ? 0 : 1),
      multi_(static_cast<std::uint32_t>(kMulti - kMultiMinus) + 5 + off_),
      zero_diff_(5 + off_) {}

namespace {
std::int32_t wrapped(std::int64_t v) {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(v));
}
std::int64_t minus(std::int64_t a, std::int64_t b) {
  return static_cast<std::int64_t>(static_cast<std::uint64_t>(a) - static_cast<std::uint64_t>(b));
}
// A time's bits plus a difference, wrapping as LASzip's 64-bit arithmetic does: a damaged stream's
// differences may carry it past the range (never undefined behaviour).
std::int64_t plus(std::int64_t a, std::int64_t b) {
  return static_cast<std::int64_t>(static_cast<std::uint64_t>(a) + static_cast<std::uint64_t>(b));
}
}  // namespace

std::int64_t GpsTimeCoder::decode(Decoder& d) {
  const std::uint32_t code_full = static_cast<std::uint32_t>(kMulti - kMultiMinus) + 1 + off_;
  for (;;) {  // a switch to another sequence decodes again
    if (diff_[last_] == 0) {
      const std::uint32_t multi = d.symbol(zero_diff_);
      if (multi == off_) {
        diff_[last_] = ic_.decode(d, 0, 0);
        time_[last_] = plus(time_[last_], diff_[last_]);
        extreme_[last_] = 0;
      } else if (multi == off_ + 1) {
        decode_full(d);
      } else if (multi > off_ + 1) {
        last_ = (last_ + multi - off_ - 1) & 3;
        continue;
      }  // else unchanged (v2)
    } else {
      const std::uint32_t multi = d.symbol(multi_);
      if (multi == 1) {
        time_[last_] = plus(time_[last_], ic_.decode(d, diff_[last_], 1));
        extreme_[last_] = 0;
      } else if (multi < static_cast<std::uint32_t>(kMulti - kMultiMinus) + 1) {
        time_[last_] = plus(time_[last_], scaled_difference(d, static_cast<std::int32_t>(multi)));
      } else if (multi == code_full) {
        decode_full(d);
      } else if (multi > code_full) {
        last_ = (last_ + multi - code_full) & 3;
        continue;
      }  // else unchanged (v2)
    }
    return time_[last_];
  }
}

// The difference predicted as `multi` times the sequence's last one (0 and the extremes adopt a new
// difference after more than three in a row).
std::int32_t GpsTimeCoder::scaled_difference(Decoder& d, std::int32_t multi) {
  const std::int32_t last = diff_[last_];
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
    const std::int32_t negative = kMulti - multi;
    if (negative > kMultiMinus) {
      diff = ic_.decode(d, wrapped(std::int64_t{negative} * last), 5);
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
void GpsTimeCoder::decode_full(Decoder& d) {
  next_ = (next_ + 1) & 3;
  const std::uint64_t high = static_cast<std::uint32_t>(
      ic_.decode(d, static_cast<std::int32_t>(static_cast<std::uint64_t>(time_[last_]) >> 32), 8));
  time_[next_] = static_cast<std::int64_t>((high << 32) | d.raw_u32());
  last_ = next_;
  diff_[last_] = 0;
  extreme_[last_] = 0;
}

void GpsTimeCoder::encode(Encoder& e, std::int64_t t) {
  const std::uint32_t code_full = static_cast<std::uint32_t>(kMulti - kMultiMinus) + 1 + off_;
  for (;;) {  // a switch to another sequence codes again
    const bool zero_diff = diff_[last_] == 0;
    if (t == time_[last_] && off_ == 1) {  // v2 only: the layered items code changed times alone
      e.symbol(zero_diff ? zero_diff_ : multi_, zero_diff ? 0 : code_full - 1);
      return;
    }
    const std::int64_t d64 = minus(t, time_[last_]);
    if (d64 == static_cast<std::int32_t>(d64)) {
      const std::int32_t d = static_cast<std::int32_t>(d64);
      if (zero_diff) {
        e.symbol(zero_diff_, off_);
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
      const std::int64_t o = minus(t, time_[(last_ + other) & 3]);
      if (o == static_cast<std::int32_t>(o)) break;
    }
    if (other < 4) {
      e.symbol(zero_diff ? zero_diff_ : multi_, zero_diff ? other + off_ + 1 : code_full + other);
      last_ = (last_ + other) & 3;
      continue;
    }
    e.symbol(zero_diff ? zero_diff_ : multi_, zero_diff ? off_ + 1 : code_full);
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

// The difference as a multiple of the sequence's last one: the decoder's scaled_difference.
void GpsTimeCoder::code_multiple(Encoder& e, std::int32_t d) {
  const std::int32_t last = diff_[last_];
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

// ---- RGB and NIR ----

void decode_rgb(Decoder& d, RgbModels& m, const std::uint16_t last[3], std::uint16_t out[3]) {
  const std::uint32_t sym = d.symbol(m.used);
  const auto byte_of = [&](int model, std::int32_t predicted) {
    return static_cast<std::uint16_t>(fold(static_cast<std::int32_t>(d.symbol(m.diff[model])) + predicted));
  };
  out[0] = (sym & 1) ? byte_of(0, last[0] & 0xFF) : (last[0] & 0xFF);
  out[0] |= (sym & 2) ? static_cast<std::uint16_t>(byte_of(1, last[0] >> 8) << 8) : (last[0] & 0xFF00);
  if (sym & 64) {
    std::int32_t diff = (out[0] & 0xFF) - (last[0] & 0xFF);
    out[1] = (sym & 4) ? byte_of(2, clamp_byte(diff + (last[1] & 0xFF))) : (last[1] & 0xFF);
    if (sym & 16) {
      diff = (diff + ((out[1] & 0xFF) - (last[1] & 0xFF))) / 2;
      out[2] = byte_of(4, clamp_byte(diff + (last[2] & 0xFF)));
    } else {
      out[2] = last[2] & 0xFF;
    }
    diff = (out[0] >> 8) - (last[0] >> 8);
    out[1] |= (sym & 8) ? static_cast<std::uint16_t>(byte_of(3, clamp_byte(diff + (last[1] >> 8))) << 8)
                        : (last[1] & 0xFF00);
    if (sym & 32) {
      diff = (diff + ((out[1] >> 8) - (last[1] >> 8))) / 2;
      out[2] |= static_cast<std::uint16_t>(byte_of(5, clamp_byte(diff + (last[2] >> 8))) << 8);
    } else {
      out[2] |= last[2] & 0xFF00;
    }
  } else {  // grey: green and blue are red
    out[1] = out[2] = out[0];
  }
}

void encode_rgb(Encoder& e, RgbModels& m, const std::uint16_t last[3], const std::uint16_t v[3]) {
  const auto lo = [](std::uint16_t x) { return static_cast<std::int32_t>(x & 0xFF); };
  const auto hi = [](std::uint16_t x) { return static_cast<std::int32_t>(x >> 8); };
  std::uint32_t sym = 0;
  for (int c = 0; c < 3; ++c) {
    sym |= std::uint32_t{lo(v[c]) != lo(last[c])} << (2 * c);
    sym |= std::uint32_t{hi(v[c]) != hi(last[c])} << (2 * c + 1);
  }
  sym |= std::uint32_t{v[0] != v[1] || v[0] != v[2]} << 6;
  e.symbol(m.used, sym);
  std::int32_t diff_lo = lo(v[0]) - lo(last[0]), diff_hi = hi(v[0]) - hi(last[0]);
  if (sym & 1) e.symbol(m.diff[0], fold(diff_lo));
  if (sym & 2) e.symbol(m.diff[1], fold(diff_hi));
  if (sym & 64) {
    if (sym & 4) e.symbol(m.diff[2], fold(lo(v[1]) - clamp_byte(diff_lo + lo(last[1]))));
    if (sym & 16) {
      diff_lo = (diff_lo + lo(v[1]) - lo(last[1])) / 2;
      e.symbol(m.diff[4], fold(lo(v[2]) - clamp_byte(diff_lo + lo(last[2]))));
    }
    if (sym & 8) e.symbol(m.diff[3], fold(hi(v[1]) - clamp_byte(diff_hi + hi(last[1]))));
    if (sym & 32) {
      diff_hi = (diff_hi + hi(v[1]) - hi(last[1])) / 2;
      e.symbol(m.diff[5], fold(hi(v[2]) - clamp_byte(diff_hi + hi(last[2]))));
    }
  }
}

std::uint16_t decode_nir(Decoder& d, NirModels& m, std::uint16_t last) {
  const std::uint32_t sym = d.symbol(m.used);
  std::uint16_t v =
      (sym & 1) ? fold(static_cast<std::int32_t>(d.symbol(m.diff[0])) + (last & 0xFF)) : (last & 0xFF);
  v |= (sym & 2) ? static_cast<std::uint16_t>(
                       fold(static_cast<std::int32_t>(d.symbol(m.diff[1])) + (last >> 8)) << 8)
                 : (last & 0xFF00);
  return v;
}

void encode_nir(Encoder& e, NirModels& m, std::uint16_t last, std::uint16_t v) {
  const std::int32_t dl = (v & 0xFF) - (last & 0xFF), dh = (v >> 8) - (last >> 8);
  const std::uint32_t sym = std::uint32_t{dl != 0} | (std::uint32_t{dh != 0} << 1);
  e.symbol(m.used, sym);
  if (sym & 1) e.symbol(m.diff[0], fold(dl));
  if (sym & 2) e.symbol(m.diff[1], fold(dh));
}

// ---- wave packets ----

void decode_wave_packet(Decoder& d, WavePacketModels& m, const std::uint8_t* last, std::uint8_t* item) {
  item[-1] = static_cast<std::uint8_t>(d.symbol(m.index));
  m.last_kind = d.symbol(m.offset_kind[m.last_kind]);
  const std::uint64_t last_offset = load_le<std::uint64_t>(last);
  const std::uint32_t last_size = load_le<std::uint32_t>(last + 8);
  std::uint64_t offset;
  if (m.last_kind == 0) {
    offset = last_offset;
  } else if (m.last_kind == 1) {
    offset = last_offset + last_size;
  } else if (m.last_kind == 2) {
    m.last_offset_diff = m.ic_offset.decode(d, m.last_offset_diff);
    offset = last_offset + static_cast<std::uint64_t>(static_cast<std::int64_t>(m.last_offset_diff));
  } else {
    const std::uint64_t low = d.raw_u32();
    offset = (static_cast<std::uint64_t>(d.raw_u32()) << 32) | low;
  }
  store_le<std::uint64_t>(item, offset);
  store_le<std::int32_t>(item + 8, m.ic_size.decode(d, load_le<std::int32_t>(last + 8)));
  store_le<std::int32_t>(item + 12, m.ic_return_point.decode(d, load_le<std::int32_t>(last + 12)));
  for (std::uint32_t c = 0; c < 3; ++c)
    store_le<std::int32_t>(item + 16 + 4 * c,
                           m.ic_xyz.decode(d, load_le<std::int32_t>(last + 16 + 4 * c), c));
}

void encode_wave_packet(Encoder& e, WavePacketModels& m, const std::uint8_t* last, const std::uint8_t* item) {
  e.symbol(m.index, item[-1]);
  const std::uint64_t offset = load_le<std::uint64_t>(item), last_offset = load_le<std::uint64_t>(last);
  const std::uint32_t last_size = load_le<std::uint32_t>(last + 8);
  const auto diff = static_cast<std::int64_t>(offset - last_offset);
  std::uint32_t kind = 3;
  if (offset == last_offset)
    kind = 0;
  else if (offset == last_offset + last_size)
    kind = 1;
  else if (diff == static_cast<std::int32_t>(diff))
    kind = 2;
  e.symbol(m.offset_kind[m.last_kind], kind);
  m.last_kind = kind;
  if (kind == 2) {
    m.ic_offset.encode(e, m.last_offset_diff, static_cast<std::int32_t>(diff));
    m.last_offset_diff = static_cast<std::int32_t>(diff);
  } else if (kind == 3) {
    e.raw_u32(static_cast<std::uint32_t>(offset));
    e.raw_u32(static_cast<std::uint32_t>(offset >> 32));
  }
  m.ic_size.encode(e, load_le<std::int32_t>(last + 8), load_le<std::int32_t>(item + 8));
  m.ic_return_point.encode(e, load_le<std::int32_t>(last + 12), load_le<std::int32_t>(item + 12));
  for (std::uint32_t c = 0; c < 3; ++c)
    m.ic_xyz.encode(e, load_le<std::int32_t>(last + 16 + 4 * c), load_le<std::int32_t>(item + 16 + 4 * c), c);
}

}  // namespace lsproj::io::laz
