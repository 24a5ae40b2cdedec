#include "io/laz/laz.hpp"

#include "io/laz/codec.hpp"
#include "io/laz/items.hpp"

#include <lsproj/errors.hpp>

#include <algorithm>
#include <array>
#include <cstring>
#include <memory>

namespace lsproj::io::laz {

namespace {

// The context of a point's (number of returns n, return number r), as LASzip assigns them: one for
// each proper pair r <= n <= 5, the rest of the 8 x 8 table filled with the nearest of them.
constexpr std::uint8_t kReturnContext[8][8] = {
    {15, 14, 13, 12, 11, 10, 9, 8},  {14, 0, 1, 3, 6, 10, 10, 9},   {13, 1, 2, 4, 7, 11, 11, 10},
    {12, 3, 4, 5, 8, 12, 12, 11},    {11, 6, 7, 8, 9, 13, 13, 12},  {10, 10, 11, 12, 13, 14, 14, 13},
    {9, 10, 11, 12, 13, 14, 15, 14}, {8, 9, 10, 11, 12, 13, 14, 15}};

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
  void begin(const std::uint8_t* item) { coder_.begin(load_le<std::int64_t>(item)); }
  GpsTimeCoder coder_{false};
};

struct Rgb12State {
  void begin(const std::uint8_t* item) {
    for (int c = 0; c < 3; ++c) last_[c] = load_le<std::uint16_t>(item + 2 * c);
  }
  std::uint16_t last_[3] = {};
  RgbModels models_;
};

struct WavePacket13State {
  void begin(const std::uint8_t* item) { std::memcpy(last_, item + 1, 28); }
  std::uint8_t last_[28] = {};
  WavePacketModels models_;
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

// GPSTIME11 v2 (a double).
class GpsTime11 final : public ItemDecoder, GpsTime11State {
 public:
  void start(const std::uint8_t* item) override { begin(item); }
  void next(Decoder& d, std::uint8_t* item) override { store_le<std::int64_t>(item, coder_.decode(d)); }
};

// RGB12 v2 (three u16).
class Rgb12 final : public ItemDecoder, Rgb12State {
 public:
  void start(const std::uint8_t* item) override { begin(item); }
  void next(Decoder& d, std::uint8_t* item) override {
    std::uint16_t out[3];
    decode_rgb(d, models_, last_, out);
    for (int c = 0; c < 3; ++c) {
      last_[c] = out[c];
      store_le<std::uint16_t>(item + 2 * c, out[c]);
    }
  }
};

// WAVEPACKET13 v1 (29 bytes).
class WavePacket13 final : public ItemDecoder, WavePacket13State {
 public:
  void start(const std::uint8_t* item) override { begin(item); }
  void next(Decoder& d, std::uint8_t* item) override {
    decode_wave_packet(d, models_, last_, item + 1);
    std::memcpy(last_, item + 1, 28);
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
    case kWavePacket13:
      return std::make_unique<WavePacket13>();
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
  void next(Encoder& e, const std::uint8_t* item) override { coder_.encode(e, load_le<std::int64_t>(item)); }
};

class Rgb12Encoder final : public ItemEncoder, Rgb12State {
 public:
  void start(const std::uint8_t* item) override { begin(item); }
  void next(Encoder& e, const std::uint8_t* item) override {
    std::uint16_t v[3];
    for (int c = 0; c < 3; ++c) v[c] = load_le<std::uint16_t>(item + 2 * c);
    encode_rgb(e, models_, last_, v);
    for (int c = 0; c < 3; ++c) last_[c] = v[c];
  }
};

class WavePacket13Encoder final : public ItemEncoder, WavePacket13State {
 public:
  void start(const std::uint8_t* item) override { begin(item); }
  void next(Encoder& e, const std::uint8_t* item) override {
    encode_wave_packet(e, models_, last_, item + 1);
    std::memcpy(last_, item + 1, 28);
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
    case kWavePacket13:
      return std::make_unique<WavePacket13Encoder>();
    default:
      return std::make_unique<BytesEncoder>(item.size);
  }
}

}  // namespace

namespace {

// The size of each item type this reader decodes, and the version it is decoded in (0: any size).
struct KnownItem {
  std::uint16_t type, size, version, compressor;
};
constexpr KnownItem kKnownItems[] = {{kPoint10, 20, 2, kPointwise},    {kGpsTime11, 8, 2, kPointwise},
                                     {kRgb12, 6, 2, kPointwise},       {kWavePacket13, 29, 1, kPointwise},
                                     {kByte, 0, 2, kPointwise},        {kPoint14, 30, 3, kLayered},
                                     {kRgb14, 6, 3, kLayered},         {kRgbNir14, 8, 3, kLayered},
                                     {kWavePacket14, 29, 3, kLayered}, {kByte14, 0, 3, kLayered}};

}  // namespace

std::string too_short(std::size_t bytes, std::size_t needed) {
  return "its " + std::to_string(bytes) + " bytes are fewer than the " + std::to_string(needed) +
         " its head takes (the first record, raw, and in layered chunks the point and layer counts)";
}

std::size_t record_bytes_of(const Vlr& vlr) {
  std::size_t n = 0;
  for (const Item& it : vlr.items) n += it.size;
  return n;
}

Vlr vlr_for(std::uint8_t format, std::size_t extra, std::uint32_t chunk_size) {
  Vlr v;
  v.chunk_size = chunk_size;
  const auto add = [&](std::uint16_t type, std::size_t size) {
    for (const KnownItem& k : kKnownItems)
      if (k.type == type) v.items.push_back({type, static_cast<std::uint16_t>(size), k.version});
  };
  if (format <= 5) {
    v.compressor = kPointwise;
    add(kPoint10, 20);
    if (format != 0 && format != 2) add(kGpsTime11, 8);
    if (format == 2 || format == 3 || format == 5) add(kRgb12, 6);
    if (format == 4 || format == 5) add(kWavePacket13, 29);
    if (extra) add(kByte, extra);
  } else {
    v.compressor = kLayered;
    add(kPoint14, 30);
    if (format == 7) add(kRgb14, 6);
    if (format == 8 || format == 10) add(kRgbNir14, 8);
    if (format == 9 || format == 10) add(kWavePacket14, 29);
    if (extra) add(kByte14, extra);
  }
  return v;
}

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
  if (v.compressor != kPointwise && v.compressor != kLayered)
    throw bad("compressor " + std::to_string(v.compressor) +
              " is not supported (2, chunked, and 3, layered chunks, are)");
  if (v.chunk_size == 0) throw bad("chunk size 0");
  for (std::uint16_t i = 0; i < items; ++i) {
    const std::uint8_t* q = p + 34 + 6 * i;
    const Item it{load_le<std::uint16_t>(q), load_le<std::uint16_t>(q + 2), load_le<std::uint16_t>(q + 4)};
    const KnownItem* known = nullptr;
    for (const KnownItem& k : kKnownItems)
      if (k.type == it.type && (k.size == it.size || (k.size == 0 && it.size > 0))) known = &k;
    if (!known || known->compressor != v.compressor)
      throw bad("item type " + std::to_string(it.type) + " of " + std::to_string(it.size) +
                " bytes is not supported with compressor " + std::to_string(v.compressor));
    if (it.version != known->version)
      throw bad("item type " + std::to_string(it.type) + " version " + std::to_string(it.version) +
                " is not supported (version " + std::to_string(known->version) + " is)");
    v.items.push_back(it);
  }
  const std::uint16_t first = v.compressor == kPointwise ? kPoint10 : kPoint14;
  if (v.items.empty() || v.items[0].type != first)
    throw bad(std::string("the first item is not ") + (first == kPoint10 ? "POINT10" : "POINT14"));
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

namespace {

// Compressor 2: the first record raw, then every record's items in one coded stream.
class PointwiseDecoding final : public ChunkDecoding {
 public:
  PointwiseDecoding(const Vlr& vlr, std::vector<std::uint8_t> bytes)
      : vlr_(&vlr), bytes_(std::move(bytes)), record_bytes_(record_bytes_of(vlr)) {}

  void read(std::size_t count, std::uint8_t* records) override {
    if (count == 0) return;
    if (!decoder_) {
      if (bytes_.size() < record_bytes_) throw CorruptStream(too_short(bytes_.size(), record_bytes_));
      std::memcpy(records, bytes_.data(), record_bytes_);
      std::size_t at = 0;
      for (const Item& it : vlr_->items) {
        items_.push_back(item_decoder(it));
        items_.back()->start(records + at);
        at += it.size;
      }
      decoder_ = std::make_unique<Decoder>(bytes_.data() + record_bytes_, bytes_.size() - record_bytes_);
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

 private:
  const Vlr* vlr_;
  std::vector<std::uint8_t> bytes_;
  std::size_t record_bytes_;
  std::vector<std::unique_ptr<ItemDecoder>> items_;
  std::unique_ptr<Decoder> decoder_;
};

class PointwiseEncoding final : public ChunkEncoding {
 public:
  explicit PointwiseEncoding(const Vlr& vlr) : vlr_(&vlr), record_bytes_(record_bytes_of(vlr)) {
    for (const Item& it : vlr.items) items_.push_back(item_encoder(it));
  }

  void write(const std::uint8_t* record) override {
    std::size_t at = 0;
    if (first_.empty()) {  // raw, and the items' starting state
      first_.assign(record, record + record_bytes_);
      for (std::size_t i = 0; i < items_.size(); ++i) {
        items_[i]->start(record + at);
        at += vlr_->items[i].size;
      }
      return;
    }
    for (std::size_t i = 0; i < items_.size(); ++i) {
      items_[i]->next(encoder_, record + at);
      at += vlr_->items[i].size;
    }
  }

  std::vector<std::uint8_t> finish() override {
    // The coded stream is closed even after a single point: readers start their decoder there.
    std::vector<std::uint8_t> out = std::move(first_);
    const std::vector<std::uint8_t>& coded = encoder_.finish();
    out.insert(out.end(), coded.begin(), coded.end());
    return out;
  }

 private:
  const Vlr* vlr_;
  std::size_t record_bytes_;
  std::vector<std::uint8_t> first_;
  std::vector<std::unique_ptr<ItemEncoder>> items_;
  Encoder encoder_;
};

}  // namespace

ChunkReader::ChunkReader(const Vlr& vlr, std::vector<std::uint8_t> bytes)
    : body_(vlr.compressor == kLayered ? layered_chunk_decoding(vlr, std::move(bytes))
                                       : std::make_unique<PointwiseDecoding>(vlr, std::move(bytes))) {}
ChunkReader::~ChunkReader() = default;
ChunkReader::ChunkReader(ChunkReader&&) noexcept = default;
ChunkReader& ChunkReader::operator=(ChunkReader&&) noexcept = default;

void ChunkReader::read(std::size_t count, std::uint8_t* records) {
  body_->read(count, records);
}

ChunkWriter::ChunkWriter(const Vlr& vlr)
    : body_(vlr.compressor == kLayered ? layered_chunk_encoding(vlr)
                                       : std::make_unique<PointwiseEncoding>(vlr)) {}
ChunkWriter::~ChunkWriter() = default;

void ChunkWriter::write(const std::uint8_t* record) {
  body_->write(record);
  ++points_;
}

std::vector<std::uint8_t> ChunkWriter::finish() {
  return body_->finish();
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
