// LASzip's layered chunks (compressor 3, LAS point formats 6-10). A chunk is its first record raw,
// the number of points, the byte count of every layer, then the layers: each field group is coded
// in a stream of its own, so a reader may skip groups, and a group that never changes within the
// chunk is left out (0 bytes: every record keeps the first one's values). Each of the four scanner
// channels keeps its own models and last values, created from the channel coded before when it
// first occurs in the chunk.
#include "io/laz/items.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <memory>
#include <optional>

namespace lsproj::io::laz {

namespace {

// LASzip's context of (number of returns n, return number r) for the x y differences, six classes
// for LAS 1.4's 16 x 16 pairs (the proper pairs r <= n apart, the others mapped near them).
constexpr std::uint8_t kReturnMap6[16][16] = {
    {0, 1, 2, 3, 4, 5, 3, 4, 4, 5, 5, 5, 5, 5, 5, 5}, {1, 0, 1, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3},
    {2, 1, 2, 4, 4, 4, 4, 4, 4, 4, 4, 3, 3, 3, 3, 3}, {3, 3, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4},
    {4, 3, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4}, {5, 3, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4},
    {3, 3, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4}, {4, 3, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4},
    {4, 3, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4}, {5, 3, 4, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4},
    {5, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4}, {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 4, 4, 4},
    {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 5, 4, 4}, {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 5, 4},
    {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 5}, {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5}};
// The return level: |n - r|, at most 7.
std::uint32_t return_level(std::uint32_t n, std::uint32_t r) {
  return std::min<std::uint32_t>(n > r ? n - r : r - n, 7);
}

// ---- layers ----

// A layer being read: its coded bytes, or none (the field group never changes in the chunk).
struct InLayer {
  std::optional<Decoder> d;
};
// A layer being written, and whether its values changed at all (else it is left out).
struct OutLayer {
  Encoder e;
  bool changed = false;
};

// ---- POINT14 (30 bytes) ----

// The fields of a LAS 1.4 record as LASzip codes them.
struct Point14 {
  std::uint32_t x = 0, y = 0;
  std::int32_t z = 0;
  std::uint16_t intensity = 0;
  std::uint8_t r = 0, n = 0;  // return number, number of returns
  std::uint8_t flags = 0;     // edge of flight line << 5 | scan direction << 4 | classification flags
  std::uint8_t channel = 0;   // scanner channel
  std::uint8_t classification = 0, user_data = 0;
  std::int16_t scan_angle = 0;
  std::uint16_t source = 0;
  std::int64_t gps = 0;      // the double's bits
  bool gps_changed = false;  // for the next record's context

  static Point14 from(const std::uint8_t* p) {
    Point14 q;
    q.x = load_le<std::uint32_t>(p);
    q.y = load_le<std::uint32_t>(p + 4);
    q.z = load_le<std::int32_t>(p + 8);
    q.intensity = load_le<std::uint16_t>(p + 12);
    q.r = p[14] & 15;
    q.n = p[14] >> 4;
    q.flags = static_cast<std::uint8_t>((p[15] & 15) | (((p[15] >> 6) & 1) << 4) | ((p[15] >> 7) << 5));
    q.channel = (p[15] >> 4) & 3;
    q.classification = p[16];
    q.user_data = p[17];
    q.scan_angle = load_le<std::int16_t>(p + 18);
    q.source = load_le<std::uint16_t>(p + 20);
    q.gps = load_le<std::int64_t>(p + 22);
    return q;
  }
  void to(std::uint8_t* p) const {
    store_le(p, x);
    store_le(p + 4, y);
    store_le(p + 8, z);
    store_le(p + 12, intensity);
    p[14] = static_cast<std::uint8_t>(r | (n << 4));
    p[15] = static_cast<std::uint8_t>((flags & 15) | (channel << 4) | (((flags >> 4) & 1) << 6) |
                                      ((flags >> 5) << 7));
    p[16] = classification;
    p[17] = user_data;
    store_le(p + 18, scan_angle);
    store_le(p + 20, source);
    store_le(p + 22, gps);
  }
};

// One scanner channel's POINT14 state, begun from the record before it.
struct Point14Context {
  explicit Point14Context(const Point14& from) : last(from) {
    last.gps_changed = false;
    for (auto& z : last_z) z = from.z;
    for (auto& i : last_intensity) i = from.intensity;
    gps.begin(from.gps);
  }
  Point14 last;
  std::vector<SymbolModel> changed = std::vector<SymbolModel>(8, SymbolModel(128));
  SymbolModel channel{3}, return_gps_same{13};
  LazyModels returns{16}, return_numbers{16};
  IntegerDecoder ic_dx{32, 2}, ic_dy{32, 22}, ic_z{32, 20};
  Median5 median_x[12], median_y[12];
  std::int32_t last_z[8] = {};
  LazyModels classification{256}, flags{64}, user_data{256};
  IntegerDecoder ic_intensity{16, 4}, ic_scan_angle{16, 2}, ic_source{16};
  std::uint16_t last_intensity[8] = {};
  GpsTimeCoder gps{true};
};

// The layers of POINT14, in the order of their byte counts.
enum Point14Layer {
  kXY,
  kZ,
  kClass,
  kFlags,
  kIntensity,
  kScanAngle,
  kUserData,
  kSource,
  kGps,
  kPoint14Layers
};

// The contexts every item after POINT14 derives from the return numbers.
struct ReturnContext {
  std::uint32_t m, l, cpr, single;
  explicit ReturnContext(const Point14& p)
      : m(kReturnMap6[p.n][p.r]),
        l(return_level(p.n, p.r)),
        cpr(std::uint32_t{p.r == 1} + (p.r >= p.n ? 2u : 0u)),
        single(p.n == 1) {}
};

std::uint32_t last_return_context(const Point14& last) {
  return std::uint32_t{last.r == 1} + (last.r >= last.n ? 2u : 0u) + (last.gps_changed ? 4u : 0u);
}

// An item's side of a layered chunk: its layers, its first record, then each record in turn. The
// context the items after POINT14 follow is, as LASzip sets it (and its readers expect), the first
// record's scanner channel, then the channel of a record that switches channels, else 0.
class LayeredItem {
 public:
  virtual ~LayeredItem() = default;
  virtual std::size_t layers() const = 0;
  virtual void begin(const std::uint8_t* item, std::uint32_t& context) = 0;
  virtual void decode(std::vector<InLayer>& in, std::uint8_t* item, std::uint32_t& context) = 0;
  virtual void encode(std::vector<OutLayer>& out, const std::uint8_t* item, std::uint32_t& context) = 0;
};

class Point14Item final : public LayeredItem {
 public:
  std::size_t layers() const override { return kPoint14Layers; }
  void begin(const std::uint8_t* item, std::uint32_t& context) override {
    const Point14 p = Point14::from(item);
    for (auto& c : ctx_) c.reset();
    current_ = p.channel;
    ctx_[current_] = std::make_unique<Point14Context>(p);
    context = current_;
  }

  void decode(std::vector<InLayer>& in, std::uint8_t* item, std::uint32_t& context) override {
    Point14Context* c = ctx_[current_].get();
    Decoder& xy = *in[kXY].d;
    const std::uint32_t changed = xy.symbol(c->changed[last_return_context(c->last)]);
    if (changed & 64) {
      const std::uint32_t channel = (current_ + xy.symbol(c->channel) + 1) % 4;
      if (!ctx_[channel]) ctx_[channel] = std::make_unique<Point14Context>(c->last);
      current_ = channel;
      c = ctx_[channel].get();
      c->last.channel = static_cast<std::uint8_t>(channel);
    }
    context = (changed & 64) ? current_ : 0;
    Point14& p = c->last;
    const std::uint32_t gps_change = (changed >> 4) & 1;
    if (changed & 4) {
      const std::uint8_t last_n = p.n;
      p.n = static_cast<std::uint8_t>(xy.symbol(c->returns[last_n]));
    }
    const std::uint8_t last_r = p.r;
    switch (changed & 3) {
      case 1:
        p.r = (last_r + 1) % 16;
        break;
      case 2:
        p.r = (last_r + 15) % 16;
        break;
      case 3:
        p.r = gps_change ? static_cast<std::uint8_t>(xy.symbol(c->return_numbers[last_r]))
                         : static_cast<std::uint8_t>((last_r + xy.symbol(c->return_gps_same) + 2) % 16);
        break;
      default:
        break;
    }
    const ReturnContext rc(p);
    const std::uint32_t xi = (rc.m << 1) | gps_change;
    const std::int32_t dx = c->ic_dx.decode(xy, c->median_x[xi].get(), rc.single);
    p.x += static_cast<std::uint32_t>(dx);
    c->median_x[xi].add(dx);
    std::uint32_t k = c->ic_dx.last_k();
    const std::int32_t dy = c->ic_dy.decode(xy, c->median_y[xi].get(), rc.single + (k < 20 ? k & ~1u : 20));
    p.y += static_cast<std::uint32_t>(dy);
    c->median_y[xi].add(dy);
    if (in[kZ].d) {
      k = (c->ic_dx.last_k() + c->ic_dy.last_k()) / 2;
      p.z = c->ic_z.decode(*in[kZ].d, c->last_z[rc.l], rc.single + (k < 18 ? k & ~1u : 18));
      c->last_z[rc.l] = p.z;
    }
    if (in[kClass].d) {
      const std::uint32_t ccc = ((p.classification & 0x1Fu) << 1) + (rc.cpr == 3 ? 1u : 0u);
      p.classification =
          static_cast<std::uint8_t>(in[kClass].d->symbol(c->classification[static_cast<std::uint8_t>(ccc)]));
    }
    if (in[kFlags].d) p.flags = static_cast<std::uint8_t>(in[kFlags].d->symbol(c->flags[p.flags]));
    if (in[kIntensity].d) {
      const std::uint32_t ii = (rc.cpr << 1) | gps_change;
      p.intensity = static_cast<std::uint16_t>(
          c->ic_intensity.decode(*in[kIntensity].d, c->last_intensity[ii], rc.cpr));
      c->last_intensity[ii] = p.intensity;
    }
    if (in[kScanAngle].d && (changed & 8))
      p.scan_angle =
          static_cast<std::int16_t>(c->ic_scan_angle.decode(*in[kScanAngle].d, p.scan_angle, gps_change));
    if (in[kUserData].d)
      p.user_data = static_cast<std::uint8_t>(
          in[kUserData].d->symbol(c->user_data[static_cast<std::uint8_t>(p.user_data / 4)]));
    if (in[kSource].d && (changed & 32))
      p.source = static_cast<std::uint16_t>(c->ic_source.decode(*in[kSource].d, p.source));
    if (in[kGps].d && gps_change) p.gps = c->gps.decode(*in[kGps].d);
    p.to(item);
    p.gps_changed = gps_change != 0;
  }

  void encode(std::vector<OutLayer>& out, const std::uint8_t* item, std::uint32_t& context) override {
    const Point14 q = Point14::from(item);
    Point14Context* c = ctx_[current_].get();
    const std::uint32_t lpr = last_return_context(c->last);
    const Point14* last = &c->last;
    if (q.channel != current_ && ctx_[q.channel]) last = &ctx_[q.channel]->last;
    const bool source_change = q.source != last->source, gps_change = q.gps != last->gps,
               angle_change = q.scan_angle != last->scan_angle;
    const std::uint8_t last_n = last->n, last_r = last->r;
    std::uint32_t changed = (std::uint32_t{q.channel != current_} << 6) |
                            (std::uint32_t{source_change} << 5) | (std::uint32_t{gps_change} << 4) |
                            (std::uint32_t{angle_change} << 3) | (std::uint32_t{q.n != last_n} << 2);
    if (q.r != last_r) changed |= q.r == (last_r + 1) % 16 ? 1u : q.r == (last_r + 15) % 16 ? 2u : 3u;
    Encoder& xy = out[kXY].e;
    xy.symbol(c->changed[lpr], changed);
    if (changed & 64) {
      xy.symbol(c->channel, (q.channel + 4u - current_ - 1) % 4);
      if (!ctx_[q.channel]) ctx_[q.channel] = std::make_unique<Point14Context>(c->last);
      current_ = q.channel;
      c = ctx_[current_].get();
    }
    context = (changed & 64) ? current_ : 0;
    Point14& p = c->last;
    if (changed & 4) xy.symbol(c->returns[last_n], q.n);
    if ((changed & 3) == 3) {
      if (gps_change)
        xy.symbol(c->return_numbers[last_r], q.r);
      else
        xy.symbol(c->return_gps_same, (q.r + 16u - last_r) % 16 - 2);
    }
    const ReturnContext rc(q);
    const std::uint32_t xi = (rc.m << 1) | std::uint32_t{gps_change};
    const auto dx = static_cast<std::int32_t>(q.x - p.x), dy = static_cast<std::int32_t>(q.y - p.y);
    c->ic_dx.encode(xy, c->median_x[xi].get(), dx, rc.single);
    c->median_x[xi].add(dx);
    std::uint32_t k = c->ic_dx.last_k();
    c->ic_dy.encode(xy, c->median_y[xi].get(), dy, rc.single + (k < 20 ? k & ~1u : 20));
    c->median_y[xi].add(dy);
    k = (c->ic_dx.last_k() + c->ic_dy.last_k()) / 2;
    c->ic_z.encode(out[kZ].e, c->last_z[rc.l], q.z, rc.single + (k < 18 ? k & ~1u : 18));
    c->last_z[rc.l] = q.z;
    out[kZ].changed = true;  // LASzip writes the z layer always
    const std::uint32_t ccc = ((p.classification & 0x1Fu) << 1) + (rc.cpr == 3 ? 1u : 0u);
    out[kClass].e.symbol(c->classification[static_cast<std::uint8_t>(ccc)], q.classification);
    out[kClass].changed |= q.classification != p.classification;
    out[kFlags].e.symbol(c->flags[p.flags], q.flags);
    out[kFlags].changed |= q.flags != p.flags;
    const std::uint32_t ii = (rc.cpr << 1) | std::uint32_t{gps_change};
    c->ic_intensity.encode(out[kIntensity].e, c->last_intensity[ii], q.intensity, rc.cpr);
    c->last_intensity[ii] = q.intensity;
    out[kIntensity].changed |= q.intensity != p.intensity;
    if (angle_change) {
      c->ic_scan_angle.encode(out[kScanAngle].e, p.scan_angle, q.scan_angle, gps_change);
      out[kScanAngle].changed = true;
    }
    out[kUserData].e.symbol(c->user_data[static_cast<std::uint8_t>(p.user_data / 4)], q.user_data);
    out[kUserData].changed |= q.user_data != p.user_data;
    if (source_change) {
      c->ic_source.encode(out[kSource].e, p.source, q.source);
      out[kSource].changed = true;
    }
    if (gps_change) {
      c->gps.encode(out[kGps].e, q.gps);
      out[kGps].changed = true;
    }
    p = q;
    p.gps_changed = gps_change;
  }

 private:
  std::array<std::unique_ptr<Point14Context>, 4> ctx_;
  std::uint32_t current_ = 0;
};

// ---- the items after POINT14 ----

// Their per-channel models and last values. As LASzip 3 does (and its readers must), a switch to a
// channel already seen in the chunk keeps coding against the last values of the channel coded
// before; only a channel's first occurrence copies them into its own.
template <class Models, class Last>
class Channels {
 public:
  // `fresh`: the models as a channel starts them (copied at each channel's first occurrence).
  explicit Channels(Models fresh = Models()) : fresh_(std::move(fresh)) {}
  void begin(std::uint32_t context, const Last& from) {
    for (auto& m : models_) m.reset();
    current_ = context;
    models_[current_] = std::make_unique<Models>(fresh_);
    last_[current_] = from;
  }
  std::pair<Models&, Last&> at(std::uint32_t context) {
    Last* last = &last_[current_];
    if (context != current_) {
      current_ = context;
      if (!models_[current_]) {
        models_[current_] = std::make_unique<Models>(fresh_);
        last_[current_] = *last;
        last = &last_[current_];
      }
    }
    return {*models_[current_], *last};
  }

 private:
  Models fresh_;
  std::array<std::unique_ptr<Models>, 4> models_;
  std::array<Last, 4> last_{};
  std::uint32_t current_ = 0;
};

using Rgb = std::array<std::uint16_t, 3>;
Rgb rgb_from(const std::uint8_t* p) {
  return {load_le<std::uint16_t>(p), load_le<std::uint16_t>(p + 2), load_le<std::uint16_t>(p + 4)};
}
void rgb_to(std::uint8_t* p, const Rgb& v) {
  for (int c = 0; c < 3; ++c) store_le(p + 2 * c, v[c]);
}

class Rgb14Item final : public LayeredItem {
 public:
  std::size_t layers() const override { return 1; }
  void begin(const std::uint8_t* item, std::uint32_t& context) override {
    ch_.begin(context, rgb_from(item));
  }
  void decode(std::vector<InLayer>& in, std::uint8_t* item, std::uint32_t& context) override {
    auto [m, last] = ch_.at(context);
    if (in[0].d) {
      Rgb v;
      decode_rgb(*in[0].d, m, last.data(), v.data());
      last = v;
    }
    rgb_to(item, last);
  }
  void encode(std::vector<OutLayer>& out, const std::uint8_t* item, std::uint32_t& context) override {
    auto [m, last] = ch_.at(context);
    const Rgb v = rgb_from(item);
    encode_rgb(out[0].e, m, last.data(), v.data());
    out[0].changed |= v != last;
    last = v;
  }

 private:
  Channels<RgbModels, Rgb> ch_;
};

struct RgbNirModels {
  RgbModels rgb;
  NirModels nir;
};
using RgbNir = std::array<std::uint16_t, 4>;

class RgbNir14Item final : public LayeredItem {
 public:
  std::size_t layers() const override { return 2; }
  void begin(const std::uint8_t* item, std::uint32_t& context) override { ch_.begin(context, from(item)); }
  void decode(std::vector<InLayer>& in, std::uint8_t* item, std::uint32_t& context) override {
    auto [m, last] = ch_.at(context);
    if (in[0].d) {
      std::uint16_t v[3];
      decode_rgb(*in[0].d, m.rgb, last.data(), v);
      std::memcpy(last.data(), v, sizeof v);
    }
    if (in[1].d) last[3] = decode_nir(*in[1].d, m.nir, last[3]);
    for (int c = 0; c < 4; ++c) store_le(item + 2 * c, last[c]);
  }
  void encode(std::vector<OutLayer>& out, const std::uint8_t* item, std::uint32_t& context) override {
    auto [m, last] = ch_.at(context);
    const RgbNir v = from(item);
    encode_rgb(out[0].e, m.rgb, last.data(), v.data());
    out[0].changed |= v[0] != last[0] || v[1] != last[1] || v[2] != last[2];
    encode_nir(out[1].e, m.nir, last[3], v[3]);
    out[1].changed |= v[3] != last[3];
    last = v;
  }

 private:
  static RgbNir from(const std::uint8_t* p) {
    return {load_le<std::uint16_t>(p), load_le<std::uint16_t>(p + 2), load_le<std::uint16_t>(p + 4),
            load_le<std::uint16_t>(p + 6)};
  }
  Channels<RgbNirModels, RgbNir> ch_;
};

using WavePacket = std::array<std::uint8_t, 29>;

class WavePacket14Item final : public LayeredItem {
 public:
  std::size_t layers() const override { return 1; }
  void begin(const std::uint8_t* item, std::uint32_t& context) override { ch_.begin(context, from(item)); }
  void decode(std::vector<InLayer>& in, std::uint8_t* item, std::uint32_t& context) override {
    auto [m, last] = ch_.at(context);
    if (in[0].d) {
      WavePacket v;
      decode_wave_packet(*in[0].d, m, last.data() + 1, v.data() + 1);
      last = v;
    }
    std::memcpy(item, last.data(), last.size());
  }
  void encode(std::vector<OutLayer>& out, const std::uint8_t* item, std::uint32_t& context) override {
    auto [m, last] = ch_.at(context);
    const WavePacket v = from(item);
    encode_wave_packet(out[0].e, m, last.data() + 1, v.data() + 1);
    out[0].changed |= v != last;
    last = v;
  }

 private:
  static WavePacket from(const std::uint8_t* p) {
    WavePacket w;
    std::memcpy(w.data(), p, w.size());
    return w;
  }
  Channels<WavePacketModels, WavePacket> ch_;
};

// BYTE14: a layer per extra byte, each byte's difference from the last.
class Bytes14Item final : public LayeredItem {
 public:
  explicit Bytes14Item(std::size_t n) : n_(n), ch_(std::vector<SymbolModel>(n, SymbolModel(256))) {}
  std::size_t layers() const override { return n_; }
  void begin(const std::uint8_t* item, std::uint32_t& context) override {
    ch_.begin(context, std::vector<std::uint8_t>(item, item + n_));
  }
  void decode(std::vector<InLayer>& in, std::uint8_t* item, std::uint32_t& context) override {
    auto [m, last] = ch_.at(context);
    for (std::size_t i = 0; i < n_; ++i) {
      if (in[i].d) last[i] = fold(last[i] + static_cast<std::int32_t>(in[i].d->symbol(m[i])));
      item[i] = last[i];
    }
  }
  void encode(std::vector<OutLayer>& out, const std::uint8_t* item, std::uint32_t& context) override {
    auto [m, last] = ch_.at(context);
    for (std::size_t i = 0; i < n_; ++i) {
      out[i].e.symbol(m[i], fold(item[i] - last[i]));
      out[i].changed |= item[i] != last[i];
      last[i] = item[i];
    }
  }

 private:
  std::size_t n_;
  Channels<std::vector<SymbolModel>, std::vector<std::uint8_t>> ch_;
};

std::vector<std::unique_ptr<LayeredItem>> layered_items(const Vlr& vlr) {
  std::vector<std::unique_ptr<LayeredItem>> items;
  for (const Item& it : vlr.items) {
    switch (it.type) {
      case kPoint14:
        items.push_back(std::make_unique<Point14Item>());
        break;
      case kRgb14:
        items.push_back(std::make_unique<Rgb14Item>());
        break;
      case kRgbNir14:
        items.push_back(std::make_unique<RgbNir14Item>());
        break;
      case kWavePacket14:
        items.push_back(std::make_unique<WavePacket14Item>());
        break;
      default:
        items.push_back(std::make_unique<Bytes14Item>(it.size));
        break;
    }
  }
  return items;
}

class LayeredDecoding final : public ChunkDecoding {
 public:
  LayeredDecoding(const Vlr& vlr, std::vector<std::uint8_t> bytes)
      : vlr_(&vlr),
        bytes_(std::move(bytes)),
        items_(layered_items(vlr)),
        in_(items_.size()),
        record_bytes_(record_bytes_of(vlr)) {}

  void read(std::size_t count, std::uint8_t* records) override {
    if (count == 0) return;
    if (!started_) {
      start(records);
      records += record_bytes_;
      --count;
    }
    for (std::size_t r = 0; r < count; ++r, records += record_bytes_) {
      std::size_t at = 0;
      for (std::size_t i = 0; i < items_.size(); ++i) {
        items_[i]->decode(in_[i], records + at, context_);
        at += vlr_->items[i].size;
      }
    }
  }

 private:
  // The raw first record, the point count, every layer's byte count, then the layers; a chunk too
  // short for its head, or whose layers run past its end, is damaged.
  void start(std::uint8_t* first) {
    std::size_t layers = 0;
    for (const auto& item : items_) layers += item->layers();
    const std::size_t head = record_bytes_ + 4 + 4 * layers;
    if (bytes_.size() < head) throw CorruptStream(too_short(bytes_.size(), head));
    std::memcpy(first, bytes_.data(), record_bytes_);
    std::size_t at = 0;
    for (std::size_t i = 0; i < items_.size(); ++i) {
      items_[i]->begin(first + at, context_);
      at += vlr_->items[i].size;
    }
    std::size_t pos = record_bytes_ + 4;  // the point count: the chunk table's is used
    std::uint64_t data = head;
    for (std::size_t i = 0; i < items_.size(); ++i) {
      in_[i].resize(items_[i]->layers());
      for (std::size_t l = 0; l < in_[i].size(); ++l, pos += 4) {
        const std::uint64_t n = load_le<std::uint32_t>(bytes_.data() + pos);
        if (n > bytes_.size() - data)
          throw CorruptStream("layer " + std::to_string(l) + " of item " + std::to_string(i) + "'s " +
                              std::to_string(n) + " bytes run past the chunk's " +
                              std::to_string(bytes_.size()) + " bytes");
        // POINT14's x y layer is decoded always; the others only where they hold bytes.
        if (n > 0 || (i == 0 && l == kXY))
          in_[i][l].d.emplace(bytes_.data() + data, static_cast<std::size_t>(n));
        data += n;
      }
    }
    started_ = true;
  }

  const Vlr* vlr_;
  std::vector<std::uint8_t> bytes_;
  std::vector<std::unique_ptr<LayeredItem>> items_;
  std::vector<std::vector<InLayer>> in_;
  std::size_t record_bytes_;
  std::uint32_t context_ = 0;
  bool started_ = false;
};

class LayeredEncoding final : public ChunkEncoding {
 public:
  explicit LayeredEncoding(const Vlr& vlr)
      : vlr_(&vlr), items_(layered_items(vlr)), out_(items_.size()), record_bytes_(record_bytes_of(vlr)) {
    for (std::size_t i = 0; i < items_.size(); ++i) out_[i].resize(items_[i]->layers());
  }

  void write(const std::uint8_t* record) override {
    std::size_t at = 0;
    ++points_;
    if (first_.empty()) {
      first_.assign(record, record + record_bytes_);
      for (std::size_t i = 0; i < items_.size(); ++i) {
        items_[i]->begin(record + at, context_);
        at += vlr_->items[i].size;
      }
      return;
    }
    for (std::size_t i = 0; i < items_.size(); ++i) {
      items_[i]->encode(out_[i], record + at, context_);
      at += vlr_->items[i].size;
    }
  }

  std::vector<std::uint8_t> finish() override {
    std::vector<std::uint8_t> out = std::move(first_);
    const auto put32 = [&](std::uint32_t v) {
      std::uint8_t b[4];
      store_le(b, v);
      out.insert(out.end(), b, b + 4);
    };
    put32(static_cast<std::uint32_t>(points_));
    std::vector<const std::vector<std::uint8_t>*> layers;
    for (std::size_t i = 0; i < items_.size(); ++i) {
      for (std::size_t l = 0; l < out_[i].size(); ++l) {
        OutLayer& layer = out_[i][l];
        // POINT14's x y and z layers are closed always (LASzip's readers expect them).
        const bool kept = layer.changed || (i == 0 && (l == kXY || l == kZ));
        const std::vector<std::uint8_t>* bytes = kept ? &layer.e.finish() : nullptr;
        put32(bytes ? static_cast<std::uint32_t>(bytes->size()) : 0);
        layers.push_back(bytes);
      }
    }
    for (const auto* bytes : layers)
      if (bytes) out.insert(out.end(), bytes->begin(), bytes->end());
    return out;
  }

 private:
  const Vlr* vlr_;
  std::vector<std::unique_ptr<LayeredItem>> items_;
  std::vector<std::vector<OutLayer>> out_;
  std::vector<std::uint8_t> first_;
  std::size_t record_bytes_, points_ = 0;
  std::uint32_t context_ = 0;
};

}  // namespace

std::unique_ptr<ChunkDecoding> layered_chunk_decoding(const Vlr& vlr, std::vector<std::uint8_t> bytes) {
  return std::make_unique<LayeredDecoding>(vlr, std::move(bytes));
}

std::unique_ptr<ChunkEncoding> layered_chunk_encoding(const Vlr& vlr) {
  return std::make_unique<LayeredEncoding>(vlr);
}

}  // namespace lsproj::io::laz
