#include "io/e57.hpp"

#include <lsproj/errors.hpp>

#include <pugixml.hpp>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <deque>
#include <fstream>
#include <limits>

namespace lsproj::io {

namespace {

constexpr std::uint64_t kPage = 1024;
constexpr std::uint64_t kPayload = 1020;  // the page's last 4 bytes are its CRC-32C
constexpr std::uint64_t kMaxXml = std::uint64_t{64} << 20;

std::string at_byte(std::uint64_t offset) { return "byte " + std::to_string(offset); }

std::uint32_t crc32c(const std::uint8_t* data, std::size_t n) {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ ((c & 1) ? 0x82F63B78u : 0u);
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) crc = table[(crc ^ data[i]) & 0xFF] ^ (crc >> 8);
  return crc ^ 0xFFFFFFFFu;
}

// The file as pages: logical bytes read at physical offsets, every page checked against its CRC
// when first loaded.
class PagedFile {
 public:
  explicit PagedFile(std::string path) : path_(std::move(path)), in_(path_, std::ios::binary) {
    if (!in_) throw InputError(path_, "", "cannot open the file");
    in_.seekg(0, std::ios::end);
    size_ = static_cast<std::uint64_t>(in_.tellg());
    if (size_ % kPage != 0 || size_ < kPage)
      throw InputError(path_, "", "an E57 file is whole 1024-byte pages; this one has " + std::to_string(size_) +
                                      " bytes");
  }
  const std::string& path() const { return path_; }
  std::uint64_t size() const { return size_; }

  // n logical bytes from physical offset `at`, across pages; returns the physical offset after them.
  std::uint64_t read(std::uint64_t at, void* dst, std::uint64_t n, const char* what) {
    auto* out = static_cast<std::uint8_t*>(dst);
    while (n > 0) {
      const std::uint64_t page = at / kPage, in_page = at % kPage;
      if (in_page >= kPayload) throw InputError(path_, at_byte(at), std::string(what) + " starts inside a page's CRC");
      load(page, what);
      const std::uint64_t take = std::min(n, kPayload - in_page);
      std::memcpy(out, page_.data() + in_page, take);
      out += take;
      n -= take;
      at += take;
      if (at % kPage == kPayload) at += kPage - kPayload;
    }
    return at;
  }
  // The physical offset n logical bytes after `at`.
  static std::uint64_t advance(std::uint64_t at, std::uint64_t n) {
    const std::uint64_t logical = at / kPage * kPayload + at % kPage + n;
    return logical / kPayload * kPage + logical % kPayload;
  }

 private:
  void load(std::uint64_t page, const char* what) {
    if (page == loaded_) return;
    if ((page + 1) * kPage > size_)
      throw InputError(path_, at_byte(page * kPage), std::string(what) + " runs past the end of the file");
    in_.seekg(static_cast<std::streamoff>(page * kPage));
    in_.read(reinterpret_cast<char*>(page_.data()), kPage);
    if (!in_) throw InputError(path_, at_byte(page * kPage), "cannot read the page");
    const std::uint32_t stored = (std::uint32_t{page_[1020]} << 24) | (std::uint32_t{page_[1021]} << 16) |
                                 (std::uint32_t{page_[1022]} << 8) | std::uint32_t{page_[1023]};
    if (crc32c(page_.data(), kPayload) != stored)
      throw InputError(path_, at_byte(page * kPage), "the page's CRC-32C does not match its bytes");
    loaded_ = page;
  }

  std::string path_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
  std::uint64_t loaded_ = std::numeric_limits<std::uint64_t>::max();
  std::array<std::uint8_t, kPage> page_{};
};

template <class T>
T little(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

struct Header {
  std::uint32_t major = 0, minor = 0;
  std::uint64_t length = 0, xml_offset = 0, xml_length = 0, page_size = 0;
};

Header read_header(PagedFile& f) {
  std::uint8_t b[48];
  f.read(0, b, 48, "the file header");
  if (std::memcmp(b, "ASTM-E57", 8) != 0) throw InputError(f.path(), "byte 0", "not an E57 file (no ASTM-E57 signature)");
  Header h{little<std::uint32_t>(b + 8),  little<std::uint32_t>(b + 12), little<std::uint64_t>(b + 16),
           little<std::uint64_t>(b + 24), little<std::uint64_t>(b + 32), little<std::uint64_t>(b + 40)};
  if (h.major != 1) throw InputError(f.path(), "byte 8", "E57 version " + std::to_string(h.major) + " is not read (1 is)");
  if (h.page_size != kPage) throw InputError(f.path(), "byte 40", "the page size must be 1024");
  if (h.length != f.size())
    throw InputError(f.path(), "byte 16", "the header claims " + std::to_string(h.length) + " bytes, the file has " +
                                              std::to_string(f.size()));
  if (h.xml_offset >= f.size() || h.xml_length > kMaxXml ||
      PagedFile::advance(h.xml_offset, h.xml_length) > f.size())
    throw InputError(f.path(), "byte 24", "the XML section lies outside the file");
  return h;
}

pugi::xml_document read_xml(PagedFile& f, const Header& h) {
  std::vector<std::uint8_t> text(h.xml_length);
  f.read(h.xml_offset, text.data(), text.size(), "the XML section");
  pugi::xml_document doc;
  // pugixml expands only XML's five entities and character references, and reads no DTD.
  const pugi::xml_parse_result r = doc.load_buffer(text.data(), text.size(), pugi::parse_default, pugi::encoding_utf8);
  if (!r)
    throw InputError(f.path(), "XML byte " + std::to_string(r.offset), std::string("bad XML (") + r.description() + ")");
  return doc;
}

// A child's number, or `fallback` where the element is missing or empty.
double number(const pugi::xml_node& parent, const char* name, double fallback) {
  const pugi::xml_node n = parent.child(name);
  if (!n || !*n.child_value()) return fallback;
  return n.text().as_double(fallback);
}

std::int64_t integer_attr(const pugi::xml_node& n, const char* name, std::int64_t fallback) {
  const pugi::xml_attribute a = n.attribute(name);
  return a ? a.as_llong(fallback) : fallback;
}

// One field of a scan's records and how its bytestream encodes it.
struct Field {
  std::string name;
  enum Kind { integer, scaled, single, dbl } kind = integer;
  std::int64_t minimum = 0, maximum = 0;
  double scale = 1, offset = 0;
  unsigned bits = 0;  // per record in the bytestream
  double float_minimum = 0, float_maximum = 0;
};

Field field_of(const PagedFile& f, const pugi::xml_node& n) {
  Field d;
  d.name = n.name();
  const std::string type = n.attribute("type").as_string();
  if (type == "Float") {
    const bool single = std::string(n.attribute("precision").as_string("double")) == "single";
    d.kind = single ? Field::single : Field::dbl;
    d.bits = single ? 32 : 64;
    d.float_minimum = n.attribute("minimum").as_double(0);
    d.float_maximum = n.attribute("maximum").as_double(0);
    return d;
  }
  if (type != "Integer" && type != "ScaledInteger")
    throw InputError(f.path(), "XML element " + d.name, "a point field of type '" + type + "' is not read");
  d.kind = type == "Integer" ? Field::integer : Field::scaled;
  d.minimum = integer_attr(n, "minimum", std::numeric_limits<std::int64_t>::min());
  d.maximum = integer_attr(n, "maximum", std::numeric_limits<std::int64_t>::max());
  d.scale = n.attribute("scale").as_double(1.0);
  d.offset = n.attribute("offset").as_double(0.0);
  if (d.maximum < d.minimum) throw InputError(f.path(), "XML element " + d.name, "its maximum is below its minimum");
  if (!std::isfinite(d.scale) || !std::isfinite(d.offset) || d.scale == 0)
    throw InputError(f.path(), "XML element " + d.name, "its scale or offset is not a finite non-zero number");
  const auto range = static_cast<std::uint64_t>(d.maximum) - static_cast<std::uint64_t>(d.minimum);
  while (d.bits < 64 && (range >> d.bits) != 0) ++d.bits;
  return d;
}

struct Scan {
  std::string name;
  std::uint64_t records = 0, section = 0;
  std::vector<Field> fields;
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  bool spherical = false;
  double color_min[3] = {0, 0, 0}, color_max[3] = {255, 255, 255};
  double intensity_min = 0, intensity_max = 1;
  bool has_intensity_limits = false;
};

std::vector<Scan> scans_of(const PagedFile& f, const pugi::xml_node& root) {
  std::vector<Scan> scans;
  for (const pugi::xml_node& child : root.child("data3D").children()) {
    Scan s;
    s.name = child.child("name").child_value();
    const pugi::xml_node points = child.child("points");
    if (!points || std::string(points.attribute("type").as_string()) != "CompressedVector")
      throw InputError(f.path(), "data3D scan " + std::to_string(scans.size()), "no points compressed vector");
    const long long records = points.attribute("recordCount").as_llong(-1);
    const long long offset = points.attribute("fileOffset").as_llong(-1);
    if (records < 0 || offset < 0)
      throw InputError(f.path(), "data3D scan " + std::to_string(scans.size()), "points lack recordCount or fileOffset");
    s.records = static_cast<std::uint64_t>(records);
    s.section = static_cast<std::uint64_t>(offset);
    for (const pugi::xml_node& field : points.child("prototype").children()) s.fields.push_back(field_of(f, field));
    const auto has = [&](const char* n) {
      return std::any_of(s.fields.begin(), s.fields.end(), [&](const Field& d) { return d.name == n; });
    };
    s.spherical = !has("cartesianX") && has("sphericalRange");
    if (!s.spherical && !(has("cartesianX") && has("cartesianY") && has("cartesianZ")))
      throw InputError(f.path(), "data3D scan " + std::to_string(scans.size()),
                       "the points have neither cartesianX/Y/Z nor sphericalRange/Azimuth/Elevation");
    if (s.spherical && !(has("sphericalAzimuth") && has("sphericalElevation")))
      throw InputError(f.path(), "data3D scan " + std::to_string(scans.size()), "spherical points lack azimuth or elevation");
    if (const pugi::xml_node pose = child.child("pose")) {
      const pugi::xml_node r = pose.child("rotation"), t = pose.child("translation");
      const Eigen::Quaterniond q(number(r, "w", 1), number(r, "x", 0), number(r, "y", 0), number(r, "z", 0));
      s.translation = {number(t, "x", 0), number(t, "y", 0), number(t, "z", 0)};
      if (!q.coeffs().allFinite() || !s.translation.allFinite() || !(q.norm() > 0))
        throw InputError(f.path(), "data3D scan " + std::to_string(scans.size()), "its pose is not finite");
      s.rotation = q.normalized();
    }
    if (const pugi::xml_node c = child.child("colorLimits")) {
      const char* names[3][2] = {{"colorRedMinimum", "colorRedMaximum"},
                                 {"colorGreenMinimum", "colorGreenMaximum"},
                                 {"colorBlueMinimum", "colorBlueMaximum"}};
      for (int k = 0; k < 3; ++k) {
        s.color_min[k] = number(c, names[k][0], 0);
        s.color_max[k] = number(c, names[k][1], 255);
      }
    }
    if (const pugi::xml_node l = child.child("intensityLimits")) {
      s.intensity_min = number(l, "intensityMinimum", 0);
      s.intensity_max = number(l, "intensityMaximum", 0);
      s.has_intensity_limits = s.intensity_max > s.intensity_min;
    }
    scans.push_back(std::move(s));
  }
  return scans;
}

// The output columns a field feeds.
const char* column_of(const std::string& field) {
  if (field == "colorRed") return "red";
  if (field == "colorGreen") return "green";
  if (field == "colorBlue") return "blue";
  if (field == "intensity") return "intensity";
  if (field == "returnIndex") return "return_number";
  if (field == "returnCount") return "number_of_returns";
  if (field == "rowIndex") return "row";
  if (field == "columnIndex") return "column";
  if (field == "timeStamp") return "gps_time";
  return nullptr;
}

ScalarType type_of_column(const std::string& column) {
  if (column == "red" || column == "green" || column == "blue" || column == "intensity") return ScalarType::u16;
  if (column == "return_number" || column == "number_of_returns") return ScalarType::u8;
  if (column == "row" || column == "column") return ScalarType::i32;
  return ScalarType::f64;
}

// One scan's compressed vector decoded record by record: its data packets read one at a time,
// each field's bytestream buffered until every field has a value.
class ScanDecoder {
 public:
  ScanDecoder(PagedFile& f, const Scan& scan) : f_(f), scan_(scan), streams_(scan.fields.size()) {
    std::uint8_t b[32];
    f_.read(scan.section, b, 32, "a compressed vector's section header");
    if (b[0] != 1) throw InputError(f_.path(), at_byte(scan.section), "not a compressed vector section (its id is not 1)");
    const std::uint64_t length = little<std::uint64_t>(b + 8);
    packet_ = little<std::uint64_t>(b + 16);
    if (length < 32 || PagedFile::advance(scan.section, length) > f_.size())
      throw InputError(f_.path(), at_byte(scan.section), "the section's length runs past the end of the file");
    end_ = PagedFile::advance(scan.section, length);
    if (scan.records > 0 && (packet_ < scan.section || packet_ >= end_))
      throw InputError(f_.path(), at_byte(scan.section), "the section's data offset lies outside it");
    // Every record takes bits of the section: a count it cannot hold is refused before decoding
    // (records of no bits at all would come out of nothing, without end).
    std::uint64_t bits = 0;
    for (const Field& d : scan.fields) bits += d.bits;
    if (scan.records > 0 && (bits == 0 || scan.records > length * 8 / bits))
      throw InputError(f_.path(), at_byte(scan.section),
                       "the compressed vector claims " + std::to_string(scan.records) + " records of " +
                           std::to_string(bits) + " bits; its section holds at most " +
                           std::to_string(bits ? length * 8 / bits : 0));
  }

  std::uint64_t decoded() const { return decoded_; }

  // The next record's field values (as doubles), or false at the end of the scan.
  bool next(std::vector<double>& values) {
    if (decoded_ == scan_.records) return false;
    values.resize(scan_.fields.size());
    for (std::size_t i = 0; i < scan_.fields.size(); ++i) {
      while (!available(i)) read_packet();
      values[i] = take(i);
    }
    ++decoded_;
    return true;
  }

 private:
  struct Stream {
    std::deque<std::uint8_t> bytes;
    unsigned bit = 0;  // bits of bytes.front() already used
  };

  bool available(std::size_t i) const {
    const Stream& s = streams_[i];
    return s.bytes.size() * 8 >= s.bit + scan_.fields[i].bits;
  }

  double take(std::size_t i) {
    Stream& s = streams_[i];
    const Field& d = scan_.fields[i];
    std::uint64_t raw = 0;
    for (unsigned got = 0; got < d.bits;) {
      const unsigned from = s.bit, n = std::min(8 - from, d.bits - got);
      raw |= static_cast<std::uint64_t>((s.bytes.front() >> from) & ((1u << n) - 1)) << got;
      got += n;
      s.bit += n;
      if (s.bit == 8) {
        s.bytes.pop_front();
        s.bit = 0;
      }
    }
    switch (d.kind) {
      case Field::single: {
        const auto u = static_cast<std::uint32_t>(raw);
        float v;
        std::memcpy(&v, &u, 4);
        return v;
      }
      case Field::dbl: {
        double v;
        std::memcpy(&v, &raw, 8);
        return v;
      }
      case Field::integer:
        return static_cast<double>(d.minimum + static_cast<std::int64_t>(raw));
      case Field::scaled:
        return static_cast<double>(d.minimum + static_cast<std::int64_t>(raw)) * d.scale + d.offset;
    }
    return 0;
  }

  void read_packet() {
    if (packet_ >= end_)
      throw InputError(f_.path(), at_byte(scan_.section),
                       "the compressed vector ends after " + std::to_string(decoded_) + " of the " +
                           std::to_string(scan_.records) + " records it claims");
    std::uint8_t head[6];
    f_.read(packet_, head, 4, "a packet header");
    const std::uint64_t length = std::uint64_t{little<std::uint16_t>(head + 2)} + 1;
    if (PagedFile::advance(packet_, length) > end_)
      throw InputError(f_.path(), at_byte(packet_), "a packet runs past its section's end");
    const std::uint64_t here = packet_;
    const std::uint64_t next = PagedFile::advance(packet_, length);
    if (head[0] == 1) {  // data; index (0) and empty (2) packets carry no records
      f_.read(PagedFile::advance(here, 4), head + 4, 2, "a data packet's bytestream count");
      const std::size_t count = little<std::uint16_t>(head + 4);
      if (count != streams_.size())
        throw InputError(f_.path(), at_byte(here), "a data packet holds " + std::to_string(count) +
                                                      " bytestreams for " + std::to_string(streams_.size()) + " fields");
      std::vector<std::uint8_t> lengths(2 * count);
      std::uint64_t at = f_.read(PagedFile::advance(here, 6), lengths.data(), lengths.size(), "the bytestream lengths");
      std::uint64_t total = 6 + lengths.size();
      for (std::size_t i = 0; i < count; ++i) total += little<std::uint16_t>(lengths.data() + 2 * i);
      if (total > length) throw InputError(f_.path(), at_byte(here), "a data packet's bytestreams are longer than it");
      for (std::size_t i = 0; i < count; ++i) {
        std::vector<std::uint8_t> buffer(little<std::uint16_t>(lengths.data() + 2 * i));
        at = f_.read(at, buffer.data(), buffer.size(), "a bytestream");
        streams_[i].bytes.insert(streams_[i].bytes.end(), buffer.begin(), buffer.end());
      }
    } else if (head[0] > 2) {
      throw InputError(f_.path(), at_byte(here), "a packet of unknown type " + std::to_string(head[0]));
    }
    packet_ = next;
  }

  PagedFile& f_;
  const Scan& scan_;
  std::vector<Stream> streams_;
  std::uint64_t packet_ = 0, end_ = 0, decoded_ = 0;
};

class E57Source : public ChunkSource {
 public:
  explicit E57Source(const std::string& path) : file_(path) {
    const Header h = read_header(file_);
    const pugi::xml_document doc = read_xml(file_, h);
    scans_ = scans_of(file_, doc.child("e57Root"));
    for (const Scan& s : scans_)
      for (const Field& d : s.fields)
        if (const char* c = column_of(d.name); c && !schema_.find(c)) schema_.add_attribute(c, type_of_column(c));
  }

  Cloud schema() const override { return schema_.empty_like(); }
  Layout layout() const override { return std::monostate{}; }

  std::size_t read(Cloud& chunk, std::size_t max_points) override {
    chunk = schema_.empty_like();
    const std::size_t rows = chunk_rows(schema_, max_points);
    std::vector<double> v;
    while (chunk.size() < rows && scan_ < scans_.size()) {
      if (scans_[scan_].records == 0) {  // an empty scan need not have a section
        ++scan_;
        continue;
      }
      if (!decoder_) decoder_ = std::make_unique<ScanDecoder>(file_, scans_[scan_]);
      if (!decoder_->next(v)) {
        decoder_.reset();
        ++scan_;
        continue;
      }
      add(chunk, scans_[scan_], v);
    }
    return chunk.size();
  }

 private:
  void add(Cloud& chunk, const Scan& s, const std::vector<double>& v) {
    double x = 0, y = 0, z = 0, r = 0, az = 0, el = 0;
    for (std::size_t i = 0; i < s.fields.size(); ++i) {
      const std::string& n = s.fields[i].name;
      if ((n == "cartesianInvalidState" || n == "sphericalInvalidState") && v[i] == 2) return;
      if (n == "cartesianX") x = v[i];
      if (n == "cartesianY") y = v[i];
      if (n == "cartesianZ") z = v[i];
      if (n == "sphericalRange") r = v[i];
      if (n == "sphericalAzimuth") az = v[i];
      if (n == "sphericalElevation") el = v[i];
    }
    if (s.spherical) {
      x = r * std::cos(el) * std::cos(az);
      y = r * std::cos(el) * std::sin(az);
      z = r * std::sin(el);
    }
    const Eigen::Vector3d p = s.rotation * Eigen::Vector3d(x, y, z) + s.translation;
    if (!p.allFinite())
      throw InputError(file_.path(), "scan " + std::to_string(scan_) + " record " + std::to_string(decoder_->decoded() - 1),
                       "a coordinate is not finite");
    chunk.push_point(p.x(), p.y(), p.z());
    const std::size_t row = chunk.size() - 1;
    for (std::size_t i = 0; i < s.fields.size(); ++i) {
      const char* c = column_of(s.fields[i].name);
      if (!c) continue;
      double value = v[i];
      const std::string& n = s.fields[i].name;
      if (n == "colorRed" || n == "colorGreen" || n == "colorBlue") {
        const int k = n == "colorRed" ? 0 : n == "colorGreen" ? 1 : 2;
        const double lo = s.color_min[k], hi = s.color_max[k] > s.color_min[k] ? s.color_max[k] : s.color_min[k] + 1;
        value = std::clamp((value - lo) / (hi - lo), 0.0, 1.0) * 65535.0;
      } else if (n == "intensity") {
        const double lo = s.has_intensity_limits ? s.intensity_min : s.fields[i].float_minimum;
        const double hi = s.has_intensity_limits ? s.intensity_max : s.fields[i].float_maximum;
        value = hi > lo ? std::clamp((value - lo) / (hi - lo), 0.0, 1.0) * 65535.0 : 0.0;
      } else if (n == "returnIndex") {
        value += 1;
      }
      chunk.find(c)->set(row, value);
    }
  }

  PagedFile file_;
  std::vector<Scan> scans_;
  Cloud schema_;
  std::size_t scan_ = 0;
  std::unique_ptr<ScanDecoder> decoder_;
};

}  // namespace

std::unique_ptr<ChunkSource> open_e57_source(const std::string& path) { return std::make_unique<E57Source>(path); }

E57Summary describe_e57(const std::string& path) {
  PagedFile file(path);
  const Header h = read_header(file);
  const pugi::xml_document doc = read_xml(file, h);
  const pugi::xml_node root = doc.child("e57Root");
  E57Summary out;
  out.version_major = h.major;
  out.version_minor = h.minor;
  out.guid = root.child("guid").child_value();
  for (const Scan& s : scans_of(file, root)) {
    E57Scan e;
    e.name = s.name;
    e.points = s.records;
    for (const Field& d : s.fields) e.fields.push_back(d.name);
    e.spherical = s.spherical;
    e.rotation[0] = s.rotation.w();
    e.rotation[1] = s.rotation.x();
    e.rotation[2] = s.rotation.y();
    e.rotation[3] = s.rotation.z();
    for (int k = 0; k < 3; ++k) e.translation[k] = s.translation[k];
    out.scans.push_back(std::move(e));
  }
  for ([[maybe_unused]] const pugi::xml_node& image : root.child("images2D").children()) ++out.images;
  return out;
}

}  // namespace lsproj::io
