#include "io/e57.hpp"

#include <lsproj/errors.hpp>
#include <lsproj/version.hpp>
#include "io/atomic_file.hpp"
#include "io/scaled.hpp"

#include <pugixml.hpp>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <deque>
#include <fstream>
#include <limits>
#include <sstream>

namespace lsproj::io {

namespace {

constexpr std::uint64_t kPage = 1024;
constexpr std::uint64_t kPayload = 1020;  // the page's last 4 bytes are its CRC-32C
constexpr std::uint64_t kMaxXml = std::uint64_t{64} << 20;

std::string at_byte(std::uint64_t offset) {
  return "byte " + std::to_string(offset);
}

std::uint32_t crc32c_table(const std::uint8_t* data, std::size_t n) {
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

#if defined(__x86_64__)
// SSE 4.2's crc32 instruction computes the same CRC-32C, 8 bytes at a time.
__attribute__((target("sse4.2"))) std::uint32_t crc32c_sse42(const std::uint8_t* p, std::size_t n) {
  std::uint64_t c = 0xFFFFFFFFu;
  for (; n >= 8; n -= 8, p += 8) {
    std::uint64_t v;
    std::memcpy(&v, p, 8);
    c = __builtin_ia32_crc32di(c, v);
  }
  auto c32 = static_cast<std::uint32_t>(c);
  for (; n > 0; --n) c32 = __builtin_ia32_crc32qi(c32, *p++);
  return c32 ^ 0xFFFFFFFFu;
}
#endif

std::uint32_t crc32c(const std::uint8_t* data, std::size_t n) {
#if defined(__x86_64__)
  static const bool sse42 = __builtin_cpu_supports("sse4.2");
  if (sse42) return crc32c_sse42(data, n);
#endif
  return crc32c_table(data, n);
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
      throw InputError(
          path_, "",
          "an E57 file is whole 1024-byte pages; this one has " + std::to_string(size_) + " bytes");
  }
  const std::string& path() const { return path_; }
  std::uint64_t size() const { return size_; }

  // n logical bytes from physical offset `at`, across pages; returns the physical offset after them.
  std::uint64_t read(std::uint64_t at, void* dst, std::uint64_t n, const char* what) {
    auto* out = static_cast<std::uint8_t*>(dst);
    while (n > 0) {
      const std::uint64_t page = at / kPage, in_page = at % kPage;
      if (in_page >= kPayload)
        throw InputError(path_, at_byte(at), std::string(what) + " starts inside a page's CRC");
      load(page, what);
      const std::uint64_t take = std::min(n, kPayload - in_page);
      std::memcpy(out, current_ + in_page, take);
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
  // Pages are read kBlockPages at a time, each checked against its CRC.
  static constexpr std::uint64_t kBlockPages = 64;

  void load(std::uint64_t page, const char* what) {
    if (page >= first_ && page < first_ + count_) {
      current_ = block_.data() + (page - first_) * kPage;
      return;
    }
    if ((page + 1) * kPage > size_)
      throw InputError(path_, at_byte(page * kPage), std::string(what) + " runs past the end of the file");
    const std::uint64_t count = std::min(kBlockPages, size_ / kPage - page);
    block_.resize(count * kPage);
    in_.seekg(static_cast<std::streamoff>(page * kPage));
    in_.read(reinterpret_cast<char*>(block_.data()), static_cast<std::streamsize>(count * kPage));
    if (!in_) throw InputError(path_, at_byte(page * kPage), "cannot read the page");
    for (std::uint64_t k = 0; k < count; ++k) {
      const std::uint8_t* p = block_.data() + k * kPage;
      const std::uint32_t stored = (std::uint32_t{p[1020]} << 24) | (std::uint32_t{p[1021]} << 16) |
                                   (std::uint32_t{p[1022]} << 8) | std::uint32_t{p[1023]};
      if (crc32c(p, kPayload) != stored) {
        count_ = 0;
        throw InputError(path_, at_byte((page + k) * kPage), "the page's CRC-32C does not match its bytes");
      }
    }
    first_ = page;
    count_ = count;
    current_ = block_.data();
  }

  std::string path_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
  std::uint64_t first_ = 0, count_ = 0;
  std::vector<std::uint8_t> block_;
  const std::uint8_t* current_ = nullptr;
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
  if (std::memcmp(b, "ASTM-E57", 8) != 0)
    throw InputError(f.path(), "byte 0", "not an E57 file (no ASTM-E57 signature)");
  Header h{little<std::uint32_t>(b + 8),  little<std::uint32_t>(b + 12), little<std::uint64_t>(b + 16),
           little<std::uint64_t>(b + 24), little<std::uint64_t>(b + 32), little<std::uint64_t>(b + 40)};
  if (h.major != 1)
    throw InputError(f.path(), "byte 8", "E57 version " + std::to_string(h.major) + " is not read (1 is)");
  if (h.page_size != kPage) throw InputError(f.path(), "byte 40", "the page size must be 1024");
  if (h.length != f.size())
    throw InputError(
        f.path(), "byte 16",
        "the header claims " + std::to_string(h.length) + " bytes, the file has " + std::to_string(f.size()));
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
  const pugi::xml_parse_result r =
      doc.load_buffer(text.data(), text.size(), pugi::parse_default, pugi::encoding_utf8);
  if (!r)
    throw InputError(f.path(), "XML byte " + std::to_string(r.offset),
                     std::string("bad XML (") + r.description() + ")");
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
  // The largest raw value: maximum - minimum for an integer; any bits of a float.
  std::uint64_t range = std::numeric_limits<std::uint64_t>::max();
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
  if (d.maximum < d.minimum)
    throw InputError(f.path(), "XML element " + d.name, "its maximum is below its minimum");
  if (!std::isfinite(d.scale) || !std::isfinite(d.offset) || d.scale == 0)
    throw InputError(f.path(), "XML element " + d.name,
                     "its scale or offset is not a finite non-zero number");
  d.range = static_cast<std::uint64_t>(d.maximum) - static_cast<std::uint64_t>(d.minimum);
  while (d.bits < 64 && (d.range >> d.bits) != 0) ++d.bits;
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
      throw InputError(f.path(), "data3D scan " + std::to_string(scans.size()),
                       "no points compressed vector");
    const long long records = points.attribute("recordCount").as_llong(-1);
    const long long offset = points.attribute("fileOffset").as_llong(-1);
    if (records < 0 || offset < 0)
      throw InputError(f.path(), "data3D scan " + std::to_string(scans.size()),
                       "points lack recordCount or fileOffset");
    s.records = static_cast<std::uint64_t>(records);
    s.section = static_cast<std::uint64_t>(offset);
    for (const pugi::xml_node& field : points.child("prototype").children())
      s.fields.push_back(field_of(f, field));
    const auto has = [&](const char* n) {
      return std::any_of(s.fields.begin(), s.fields.end(), [&](const Field& d) { return d.name == n; });
    };
    s.spherical = !has("cartesianX") && has("sphericalRange");
    if (!s.spherical && !(has("cartesianX") && has("cartesianY") && has("cartesianZ")))
      throw InputError(f.path(), "data3D scan " + std::to_string(scans.size()),
                       "the points have neither cartesianX/Y/Z nor sphericalRange/Azimuth/Elevation");
    if (s.spherical && !(has("sphericalAzimuth") && has("sphericalElevation")))
      throw InputError(f.path(), "data3D scan " + std::to_string(scans.size()),
                       "spherical points lack azimuth or elevation");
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

ScalarType type_of_column(const std::string& column) {
  if (column == "red" || column == "green" || column == "blue" || column == "intensity")
    return ScalarType::u16;
  if (column == "return_number" || column == "number_of_returns") return ScalarType::u8;
  if (column == "row" || column == "column") return ScalarType::i32;
  return ScalarType::f64;
}

// What a field is to the reader.
enum class Role {
  x,
  y,
  z,
  range,
  azimuth,
  elevation,
  invalid,
  red,
  green,
  blue,
  intensity,
  return_index,
  return_count,
  row,
  column,
  time,
  other
};

Role role_of(const std::string& n) {
  static const std::pair<const char*, Role> roles[] = {{"cartesianX", Role::x},
                                                       {"cartesianY", Role::y},
                                                       {"cartesianZ", Role::z},
                                                       {"sphericalRange", Role::range},
                                                       {"sphericalAzimuth", Role::azimuth},
                                                       {"sphericalElevation", Role::elevation},
                                                       {"cartesianInvalidState", Role::invalid},
                                                       {"sphericalInvalidState", Role::invalid},
                                                       {"colorRed", Role::red},
                                                       {"colorGreen", Role::green},
                                                       {"colorBlue", Role::blue},
                                                       {"intensity", Role::intensity},
                                                       {"returnIndex", Role::return_index},
                                                       {"returnCount", Role::return_count},
                                                       {"rowIndex", Role::row},
                                                       {"columnIndex", Role::column},
                                                       {"timeStamp", Role::time}};
  for (const auto& [name, role] : roles)
    if (n == name) return role;
  return Role::other;
}

// The output column a field of this role feeds, or nullptr.
const char* column_of(Role role) {
  switch (role) {
    case Role::red:
      return "red";
    case Role::green:
      return "green";
    case Role::blue:
      return "blue";
    case Role::intensity:
      return "intensity";
    case Role::return_index:
      return "return_number";
    case Role::return_count:
      return "number_of_returns";
    case Role::row:
      return "row";
    case Role::column:
      return "column";
    case Role::time:
      return "gps_time";
    default:
      return nullptr;
  }
}

// One scan's compressed vector decoded in batches: its data packets read one at a time, each
// field's bytestream buffered, and as many records decoded, field by field, as every field has.
class ScanDecoder {
 public:
  ScanDecoder(PagedFile& f, const Scan& scan) : f_(f), scan_(scan), streams_(scan.fields.size()) {
    std::uint8_t b[32];
    f_.read(scan.section, b, 32, "a compressed vector's section header");
    if (b[0] != 1)
      throw InputError(f_.path(), at_byte(scan.section), "not a compressed vector section (its id is not 1)");
    const std::uint64_t length = little<std::uint64_t>(b + 8);
    packet_ = little<std::uint64_t>(b + 16);
    if (length < 32 || PagedFile::advance(scan.section, length) > f_.size())
      throw InputError(f_.path(), at_byte(scan.section),
                       "the section's length runs past the end of the file");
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

  // Up to `max` next records into values[field][record]; returns how many (0 at the scan's end).
  std::size_t decode(std::size_t max, std::vector<std::vector<double>>& values) {
    const std::uint64_t left = scan_.records - decoded_;
    const std::size_t want = static_cast<std::size_t>(std::min<std::uint64_t>(max, left));
    if (want == 0) return 0;
    std::size_t n = ready();
    while (n == 0) {
      read_packet();
      n = ready();
    }
    n = std::min(n, want);
    values.resize(streams_.size());
    for (std::size_t i = 0; i < streams_.size(); ++i) take(i, n, values[i]);
    decoded_ += n;
    return n;
  }

 private:
  struct Stream {
    std::vector<std::uint8_t> bytes;
    std::size_t at = 0;  // the next byte
    unsigned bit = 0;    // bits of bytes[at] already used
    std::uint64_t bits_left() const { return (bytes.size() - at) * 8 - bit; }
  };

  // Records every field has in its buffer.
  std::size_t ready() const {
    std::uint64_t n = std::numeric_limits<std::uint64_t>::max();
    for (std::size_t i = 0; i < streams_.size(); ++i)
      if (scan_.fields[i].bits) n = std::min(n, streams_[i].bits_left() / scan_.fields[i].bits);
    return static_cast<std::size_t>(std::min<std::uint64_t>(n, std::numeric_limits<std::uint32_t>::max()));
  }

  static double value_of(const Field& d, std::uint64_t raw) {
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
      // minimum + raw, modulo 2^64: exact for every raw within the field's range (checked).
      case Field::integer:
        return static_cast<double>(static_cast<std::int64_t>(static_cast<std::uint64_t>(d.minimum) + raw));
      case Field::scaled:
        return static_cast<double>(static_cast<std::int64_t>(static_cast<std::uint64_t>(d.minimum) + raw)) *
                   d.scale +
               d.offset;
    }
    return 0;
  }

  void take(std::size_t i, std::size_t n, std::vector<double>& out) {
    Stream& s = streams_[i];
    const Field& d = scan_.fields[i];
    out.resize(n);
    if (d.kind == Field::dbl && s.bit == 0) {  // doubles: the bytes as they are
      std::memcpy(out.data(), s.bytes.data() + s.at, n * 8);
      s.at += n * 8;
    } else if (d.kind == Field::single && s.bit == 0) {
      const std::uint8_t* p = s.bytes.data() + s.at;
      for (std::size_t r = 0; r < n; ++r, p += 4) {
        float v;
        std::memcpy(&v, p, 4);
        out[r] = v;
      }
      s.at += n * 4;
    } else if (d.bits == 0) {  // minimum = maximum: no bytes, every record that value
      std::fill(out.begin(), out.end(), value_of(d, 0));
    } else if (d.bits % 8 == 0 && s.bit == 0) {  // whole bytes: little-endian loads
      const std::size_t width = d.bits / 8;
      const std::uint8_t* p = s.bytes.data() + s.at;
      for (std::size_t r = 0; r < n; ++r, p += width) {
        std::uint64_t raw = 0;
        std::memcpy(&raw, p, width);
        if (raw > d.range) out_of_range(d, r);
        out[r] = value_of(d, raw);
      }
      s.at += n * width;
    } else {
      for (std::size_t r = 0; r < n; ++r) {
        std::uint64_t raw = 0;
        for (unsigned got = 0; got < d.bits;) {
          const unsigned from = s.bit, m = std::min(8 - from, d.bits - got);
          raw |= static_cast<std::uint64_t>((s.bytes[s.at] >> from) & ((1u << m) - 1)) << got;
          got += m;
          s.bit += m;
          if (s.bit == 8) {
            ++s.at;
            s.bit = 0;
          }
        }
        if (raw > d.range) out_of_range(d, r);
        out[r] = value_of(d, raw);
      }
    }
    if (s.at > (1u << 16) && s.at * 2 > s.bytes.size()) {  // drop what was used
      s.bytes.erase(s.bytes.begin(), s.bytes.begin() + static_cast<std::ptrdiff_t>(s.at));
      s.at = 0;
    }
  }

  // An integer of more bits than its range (maximum - minimum) needs: the bytes are not the field's.
  [[noreturn]] void out_of_range(const Field& d, std::size_t r) const {
    throw InputError(f_.path(), "scan record " + std::to_string(decoded_ + r) + ", field " + d.name,
                     "a value outside the field's minimum and maximum");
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
        throw InputError(f_.path(), at_byte(here),
                         "a data packet holds " + std::to_string(count) + " bytestreams for " +
                             std::to_string(streams_.size()) + " fields");
      std::vector<std::uint8_t> lengths(2 * count);
      std::uint64_t at =
          f_.read(PagedFile::advance(here, 6), lengths.data(), lengths.size(), "the bytestream lengths");
      std::uint64_t total = 6 + lengths.size();
      for (std::size_t i = 0; i < count; ++i) total += little<std::uint16_t>(lengths.data() + 2 * i);
      if (total > length)
        throw InputError(f_.path(), at_byte(here), "a data packet's bytestreams are longer than it");
      for (std::size_t i = 0; i < count; ++i) {
        std::vector<std::uint8_t>& b = streams_[i].bytes;
        const std::size_t size = little<std::uint16_t>(lengths.data() + 2 * i);
        b.resize(b.size() + size);
        at = f_.read(at, b.data() + b.size() - size, size, "a bytestream");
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
  E57Source(const std::string& path, std::optional<std::size_t> scan) : file_(path) {
    const Header h = read_header(file_);
    const pugi::xml_document doc = read_xml(file_, h);
    scans_ = scans_of(file_, doc.child("e57Root"));
    if (scan) {
      if (*scan >= scans_.size())
        throw UsageError("scan " + std::to_string(*scan) + " was asked of " + path + ", which holds " +
                         std::to_string(scans_.size()) + " scans (numbered from 0)");
      scans_ = {scans_[*scan]};
      first_scan_ = *scan;
    }
    for (const Scan& s : scans_)
      for (const Field& d : s.fields)
        if (const char* c = column_of(role_of(d.name)); c && !schema_.find(c))
          schema_.add_attribute(c, type_of_column(c));
  }

  Cloud schema() const override { return schema_.empty_like(); }
  // The scans' coordinate encoding where they share one and need no pose; doubles otherwise.
  Layout layout() const override {
    std::optional<E57Layout> shared;
    for (const Scan& s : scans_) {
      const std::optional<E57Layout> e = cartesian_encoding(s);
      if (!e) return E57Layout{};
      if (shared && !same_encoding(*shared, *e)) return E57Layout{};
      shared = e;
    }
    return shared.value_or(E57Layout{});
  }

  std::size_t read(Cloud& chunk, std::size_t max_points) override {
    // The caller's chunk keeps its storage when it has this schema (chunks of megabytes otherwise
    // come from fresh pages each time).
    const bool same = chunk.attributes.size() == schema_.attributes.size() &&
                      std::equal(chunk.attributes.begin(), chunk.attributes.end(), schema_.attributes.begin(),
                                 [](const AttributeColumn& a, const AttributeColumn& b) {
                                   return a.name() == b.name() && a.type() == b.type();
                                 });
    if (same)
      chunk.resize(0);
    else
      chunk = schema_.empty_like();
    const std::size_t rows = chunk_rows(schema_, max_points);
    while (chunk.size() < rows && scan_ < scans_.size()) {
      if (scans_[scan_].records == 0) {  // an empty scan need not have a section
        ++scan_;
        continue;
      }
      if (!decoder_) start_scan();
      const std::size_t n = decoder_->decode(rows - chunk.size(), values_);
      if (n == 0) {
        decoder_.reset();
        ++scan_;
        continue;
      }
      add(chunk, scans_[scan_], n);
    }
    return chunk.size();
  }

 private:
  void start_scan() {
    const Scan& s = scans_[scan_];
    decoder_ = std::make_unique<ScanDecoder>(file_, s);
    roles_.clear();
    columns_.clear();
    for (const Field& d : s.fields) {
      roles_.push_back(role_of(d.name));
      const char* c = column_of(roles_.back());
      columns_.push_back(c ? static_cast<std::ptrdiff_t>(schema_.find(c) - schema_.attributes.data()) : -1);
    }
  }

  // The 16-bit level of a colour or intensity value from its limits.
  static double level(double v, double lo, double hi) {
    return hi > lo ? std::clamp((v - lo) / (hi - lo), 0.0, 1.0) * 65535.0 : 0.0;
  }

  void add(Cloud& chunk, const Scan& s, std::size_t n) {
    const std::size_t base = chunk.size();
    const std::uint64_t first = decoder_->decoded() - n;
    std::size_t kept = 0;
    std::vector<std::size_t>& rows = rows_;
    rows.resize(n);
    chunk.resize(base + n);  // then cut to the points kept
    for (std::size_t r = 0; r < n; ++r) {
      double c[6] = {0, 0, 0, 0, 0, 0};  // x y z range azimuth elevation
      bool invalid = false;
      for (std::size_t i = 0; i < roles_.size(); ++i) {
        const double v = values_[i][r];
        switch (roles_[i]) {
          case Role::x:
            c[0] = v;
            break;
          case Role::y:
            c[1] = v;
            break;
          case Role::z:
            c[2] = v;
            break;
          case Role::range:
            c[3] = v;
            break;
          case Role::azimuth:
            c[4] = v;
            break;
          case Role::elevation:
            c[5] = v;
            break;
          case Role::invalid:
            invalid = invalid || v == 2;
            break;
          default:
            break;
        }
      }
      if (invalid) continue;
      if (s.spherical) {
        c[0] = c[3] * std::cos(c[5]) * std::cos(c[4]);
        c[1] = c[3] * std::cos(c[5]) * std::sin(c[4]);
        c[2] = c[3] * std::sin(c[5]);
      }
      const Eigen::Vector3d p = s.rotation * Eigen::Vector3d(c[0], c[1], c[2]) + s.translation;
      if (!p.allFinite())
        throw InputError(
            file_.path(),
            "scan " + std::to_string(first_scan_ + scan_) + " record " + std::to_string(first + r),
            "a coordinate is not finite");
      chunk.x[base + kept] = p.x();
      chunk.y[base + kept] = p.y();
      chunk.z[base + kept] = p.z();
      rows[kept++] = r;
    }
    chunk.resize(base + kept);
    for (std::size_t i = 0; i < roles_.size(); ++i) {
      if (columns_[i] < 0) continue;
      AttributeColumn& col = chunk.attributes[static_cast<std::size_t>(columns_[i])];
      const Field& d = s.fields[i];
      for (std::size_t k = 0; k < kept; ++k) {
        double v = values_[i][rows[k]];
        switch (roles_[i]) {
          case Role::red:
            v = level(v, s.color_min[0],
                      s.color_max[0] > s.color_min[0] ? s.color_max[0] : s.color_min[0] + 1);
            break;
          case Role::green:
            v = level(v, s.color_min[1],
                      s.color_max[1] > s.color_min[1] ? s.color_max[1] : s.color_min[1] + 1);
            break;
          case Role::blue:
            v = level(v, s.color_min[2],
                      s.color_max[2] > s.color_min[2] ? s.color_max[2] : s.color_min[2] + 1);
            break;
          case Role::intensity:
            v = s.has_intensity_limits
                    ? level(v, s.intensity_min, s.intensity_max)
                    : level(
                          v,
                          d.kind == Field::integer || d.kind == Field::scaled ? static_cast<double>(d.minimum)
                                                                              : d.float_minimum,
                          d.kind == Field::integer || d.kind == Field::scaled ? static_cast<double>(d.maximum)
                                                                              : d.float_maximum);
            break;
          case Role::return_index:
            v += 1;
            break;
          default:
            break;
        }
        col.set(base + k, v);
      }
    }
  }

  // A scan's x, y, z encoding where its coordinates are cartesian and its pose is the identity.
  static std::optional<E57Layout> cartesian_encoding(const Scan& s) {
    if (s.spherical || !s.rotation.coeffs().isApprox(Eigen::Quaterniond::Identity().coeffs(), 0.0) ||
        !s.translation.isZero(0.0))
      return std::nullopt;
    E57Layout e;
    int found = 0;
    for (const Field& d : s.fields) {
      const Role r = role_of(d.name);
      const int k = r == Role::x ? 0 : r == Role::y ? 1 : r == Role::z ? 2 : -1;
      if (k < 0) continue;
      ++found;
      const auto kind = d.kind == Field::scaled   ? E57Layout::Coordinates::scaled
                        : d.kind == Field::single ? E57Layout::Coordinates::float32
                        : d.kind == Field::dbl    ? E57Layout::Coordinates::float64
                                                  : E57Layout::Coordinates::scaled;  // integers: scale 1
      if (found > 1 && kind != e.coordinates) return std::nullopt;
      e.coordinates = kind;
      e.scale[k] = d.kind == Field::scaled ? d.scale : 1.0;
      e.offset[k] = d.kind == Field::scaled ? d.offset : 0.0;
    }
    if (found != 3) return std::nullopt;
    return e;
  }
  static bool same_encoding(const E57Layout& a, const E57Layout& b) {
    return a.coordinates == b.coordinates && std::equal(a.scale, a.scale + 3, b.scale) &&
           std::equal(a.offset, a.offset + 3, b.offset);
  }

  PagedFile file_;
  std::vector<Scan> scans_;
  Cloud schema_;
  std::size_t scan_ = 0, first_scan_ = 0;  // the scan being read; the file's number of scans_[0]
  std::unique_ptr<ScanDecoder> decoder_;
  std::vector<Role> roles_;
  std::vector<std::ptrdiff_t> columns_;  // each field's attribute column, or -1
  std::vector<std::vector<double>> values_;
  std::vector<std::size_t> rows_;  // the records of a batch kept (valid)
};

// ---- Writing ----

// The logical byte stream cut into pages, each closed by its CRC-32C; page 0 (the file header and
// the section header, both known only at the end) is kept and written last.
class PageWriter {
 public:
  explicit PageWriter(AtomicFile& out) : out_(out) {}
  std::uint64_t physical() const { return pages_ * kPage + fill_; }
  void write(const void* data, std::size_t n) {
    const auto* p = static_cast<const std::uint8_t*>(data);
    while (n > 0) {
      const std::size_t take = std::min<std::size_t>(n, kPayload - fill_);
      std::memcpy(page_.data() + fill_, p, take);
      fill_ += take;
      p += take;
      n -= take;
      if (fill_ == kPayload) flush();
    }
  }
  // Overwrites bytes of page 0 (still in memory).
  void patch_first_page(std::size_t offset, const void* data, std::size_t n) {
    std::memcpy((pages_ == 0 ? page_.data() : first_.data()) + offset, data, n);
  }
  // The last page padded with zeros and written: the page count is final.
  void close() {
    if (fill_ > 0 || pages_ == 0) {
      std::fill(page_.begin() + static_cast<std::ptrdiff_t>(fill_), page_.begin() + kPayload, 0);
      fill_ = kPayload;
      flush();
    }
  }
  // Page 0, patched, sealed and written over its placeholder (after close).
  void write_first_page() {
    seal(first_);
    out_.rewrite_at(0, first_.data(), kPage);
  }
  std::uint64_t pages() const { return pages_; }

 private:
  static void seal(std::array<std::uint8_t, kPage>& page) {
    const std::uint32_t c = crc32c(page.data(), kPayload);
    for (int k = 0; k < 4; ++k)
      page[kPayload + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(c >> (24 - 8 * k));
  }
  void flush() {
    if (pages_ == 0) {
      first_ = page_;
      std::array<std::uint8_t, kPage> placeholder{};
      out_.write(placeholder.data(), kPage);
    } else {
      seal(page_);
      out_.write(page_.data(), kPage);
    }
    ++pages_;
    fill_ = 0;
  }
  AtomicFile& out_;
  std::array<std::uint8_t, kPage> page_{}, first_{};
  std::size_t fill_ = 0;
  std::uint64_t pages_ = 0;
};

template <class T>
void put(std::vector<std::uint8_t>& out, T v) {
  const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
  out.insert(out.end(), p, p + sizeof(T));
}

std::string number_text(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

class E57Sink : public ChunkSink {
 public:
  E57Sink(const std::string& path, const Cloud& schema, std::uint64_t count, const Layout& like)
      : out_(path), pages_(out_), count_(count), coordinates_(coordinates_like(like)) {
    // The fields in the schema's order: colour where its first channel is, intensity where it is.
    order_ = {0, 1, 2};
    for (const AttributeColumn& a : schema.attributes) {
      const std::string& n = a.name();
      if ((n == "red" || n == "green" || n == "blue") && !colour_) {
        colour_ = true;
        order_.insert(order_.end(), {3, 4, 5});
      } else if (n == "intensity" && !intensity_) {
        intensity_ = true;
        order_.push_back(6);
      } else if (n != "red" && n != "green" && n != "blue" && n != "intensity") {
        dropped_.push_back(n);
      }
    }
    // The file header (48 bytes), then the section header (32): both completed at the end.
    std::uint8_t zeros[80] = {};
    pages_.write(zeros, sizeof zeros);
    data_offset_ = pages_.physical();
  }

  void write(const Cloud& chunk) override {
    for (std::size_t i = 0; i < chunk.size(); ++i) {
      double p[3] = {chunk.x[i], chunk.y[i], chunk.z[i]};
      for (int k = 0; k < 3; ++k) {
        p[k] = put_coordinate(k, p[k]);
        lo_[k] = std::min(lo_[k], p[k]);
        hi_[k] = std::max(hi_[k], p[k]);
        std::uint64_t bits;
        std::memcpy(&bits, &p[k], 8);
        hash_ = (hash_ ^ bits) * 1099511628211ull;
      }
      if (colour_) {
        const char* names[3] = {"red", "green", "blue"};
        for (int k = 0; k < 3; ++k) {
          const AttributeColumn* c = chunk.find(names[k]);
          put(streams_[3 + k], c ? level(*c, i) : std::uint16_t{0});
        }
      }
      if (intensity_) put(streams_[6], level(*chunk.find("intensity"), i));
      if (++pending_ == kRecordsPerPacket) write_packet();
    }
    written_ += chunk.size();
  }

  // What one scan of cartesian doubles, colour and intensity cannot hold.
  std::vector<std::string> dropped() const override { return dropped_; }

  void commit() override {
    if (written_ != count_)
      throw OutputError(out_.path(),
                        "expected " + std::to_string(count_) + " points, got " + std::to_string(written_));
    if (pending_) write_packet();
    const std::uint64_t section_end = pages_.physical();
    const std::uint64_t section_length = logical(section_end) - logical(kSectionOffset);
    std::vector<std::uint8_t> section;
    put(section, std::uint8_t{1});
    section.resize(8, 0);
    put(section, section_length);
    put(section, data_offset_);
    put(section, std::uint64_t{0});
    pages_.patch_first_page(kSectionOffset, section.data(), section.size());
    const std::string xml = xml_text();
    const std::uint64_t xml_offset = pages_.physical();
    pages_.write(xml.data(), xml.size());
    pages_.close();
    std::vector<std::uint8_t> header;
    header.insert(header.end(), {'A', 'S', 'T', 'M', '-', 'E', '5', '7'});
    put(header, std::uint32_t{1});
    put(header, std::uint32_t{0});
    put(header, pages_.pages() * kPage);
    put(header, xml_offset);
    put(header, static_cast<std::uint64_t>(xml.size()));
    put(header, kPage);
    pages_.patch_first_page(0, header.data(), header.size());
    pages_.write_first_page();
    out_.commit();
  }

 private:
  static constexpr std::size_t kRecordsPerPacket = 2000;  // at most 32 bytes a record: packets under 64 KiB
  static constexpr std::uint64_t kSectionOffset = 48;

  // The input's precision: a LAS file's scaled integers, an E57 file's coordinates, a PLY file's
  // single floats; doubles otherwise.
  static E57Layout coordinates_like(const Layout& like) {
    E57Layout e;
    if (const auto* l = std::get_if<LasLayout>(&like)) {
      e.coordinates = E57Layout::Coordinates::scaled;
      std::copy(l->scale, l->scale + 3, e.scale);
      std::copy(l->offset, l->offset + 3, e.offset);
    } else if (const auto* given = std::get_if<E57Layout>(&like)) {
      e = *given;
    } else if (const auto* p = std::get_if<PlyLayout>(&like)) {
      const auto& props = p->elements.at(p->vertex).properties;
      const bool single = std::all_of(props.begin(), props.end(), [](const PlyProperty& q) {
        return (q.name != "x" && q.name != "y" && q.name != "z") || q.type == ScalarType::f32;
      });
      if (single) e.coordinates = E57Layout::Coordinates::float32;
    }
    return e;
  }

  // Appends coordinate v of axis k in the file's encoding; returns the value a reader gets back.
  double put_coordinate(int k, double v) {
    switch (coordinates_.coordinates) {
      case E57Layout::Coordinates::float32: {
        const auto f = static_cast<float>(v);
        put(streams_[k], f);
        return f;
      }
      case E57Layout::Coordinates::scaled: {
        const std::optional<std::int32_t> q = scaled_int32(v, coordinates_.scale[k], coordinates_.offset[k]);
        if (!q)
          throw OutputError(out_.path(), std::string("coordinate ") + "xyz"[k] + " = " + number_text(v) +
                                             " does not fit 32-bit integers of scale " +
                                             number_text(coordinates_.scale[k]) + " and offset " +
                                             number_text(coordinates_.offset[k]));
        // The bitpack codec stores raw - minimum: here minimum = INT32_MIN, in 32 bits.
        put(streams_[k], static_cast<std::uint32_t>(static_cast<std::int64_t>(*q) + 2147483648LL));
        return static_cast<double>(*q) * coordinates_.scale[k] + coordinates_.offset[k];
      }
      case E57Layout::Coordinates::float64:
        break;
    }
    put(streams_[k], v);
    return v;
  }

  // A prototype's coordinate field, as the encoding stores it.
  std::string coordinate_field(int k, const std::string& lo, const std::string& hi) const {
    switch (coordinates_.coordinates) {
      case E57Layout::Coordinates::float32:
        return "type=\"Float\" precision=\"single\" minimum=\"" + lo + "\" maximum=\"" + hi + "\"";
      case E57Layout::Coordinates::scaled:
        return "type=\"ScaledInteger\" minimum=\"-2147483648\" maximum=\"2147483647\" scale=\"" +
               number_text(coordinates_.scale[k]) + "\" offset=\"" + number_text(coordinates_.offset[k]) +
               "\"";
      case E57Layout::Coordinates::float64:
        break;
    }
    return "type=\"Float\" precision=\"double\" minimum=\"" + lo + "\" maximum=\"" + hi + "\"";
  }

  static std::uint64_t logical(std::uint64_t physical) {
    return physical / kPage * kPayload + physical % kPage;
  }

  // A colour or intensity value as 16 bits: uint16 columns as they are, floats in [0, 1] scaled,
  // anything else clamped.
  static std::uint16_t level(const AttributeColumn& c, std::size_t i) {
    double v = c.get(i);
    if (is_float(c.type()) && v >= 0 && v <= 1) v *= 65535;
    return static_cast<std::uint16_t>(std::clamp(std::round(v), 0.0, 65535.0));
  }

  void write_packet() {
    const std::vector<std::size_t>& ids = order_;
    std::vector<std::uint8_t> packet = {1, 0, 0, 0};
    put(packet, static_cast<std::uint16_t>(ids.size()));
    for (const std::size_t k : ids) put(packet, static_cast<std::uint16_t>(streams_[k].size()));
    for (const std::size_t k : ids) {
      packet.insert(packet.end(), streams_[k].begin(), streams_[k].end());
      streams_[k].clear();
    }
    while (packet.size() % 4) packet.push_back(0);
    const auto length_minus_1 = static_cast<std::uint16_t>(packet.size() - 1);
    std::memcpy(packet.data() + 2, &length_minus_1, 2);
    pages_.write(packet.data(), packet.size());
    pending_ = 0;
  }

  std::string guid() const {
    char text[40];
    std::snprintf(text, sizeof text, "{%08x-%04x-%04x-%04x-%012llx}", static_cast<unsigned>(hash_ >> 32),
                  static_cast<unsigned>((hash_ >> 16) & 0xFFFF), static_cast<unsigned>(hash_ & 0xFFFF),
                  static_cast<unsigned>(written_ & 0xFFFF), static_cast<unsigned long long>(written_ >> 16));
    return text;
  }

  std::string xml_text() const {
    const bool any = written_ > 0;
    const auto bound = [&](int k, bool low) { return number_text(any ? (low ? lo_[k] : hi_[k]) : 0.0); };
    std::ostringstream x;
    x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<e57Root type=\"Structure\" xmlns=\"http://www.astm.org/COMMIT/E57/2010-e57-v1.0\">\n"
      << "  <formatName type=\"String\"><![CDATA[ASTM E57 3D Imaging Data File]]></formatName>\n"
      << "  <guid type=\"String\"><![CDATA[" << guid() << "]]></guid>\n"
      << "  <versionMajor type=\"Integer\">1</versionMajor>\n"
      << "  <versionMinor type=\"Integer\">0</versionMinor>\n"
      << "  <e57LibraryVersion type=\"String\"><![CDATA[lsproj " << LSPROJ_VERSION_STRING
      << "]]></e57LibraryVersion>\n"
      << "  <coordinateMetadata type=\"String\"><![CDATA[]]></coordinateMetadata>\n"
      << "  <data3D type=\"Vector\" allowHeterogeneousChildren=\"1\">\n"
      << "    <vectorChild type=\"Structure\">\n"
      << "      <guid type=\"String\"><![CDATA[" << guid() << "-scan]]></guid>\n"
      << "      <name type=\"String\"><![CDATA[lsproj]]></name>\n"
      << "      <pose type=\"Structure\">\n"
      << "        <rotation type=\"Structure\"><w type=\"Float\">1</w><x type=\"Float\">0</x><y "
         "type=\"Float\">0</y>"
         "<z type=\"Float\">0</z></rotation>\n"
      << "        <translation type=\"Structure\"><x type=\"Float\">0</x><y type=\"Float\">0</y><z "
         "type=\"Float\">0</z>"
         "</translation>\n"
      << "      </pose>\n"
      << "      <cartesianBounds type=\"Structure\">\n";
    const char* axes[3] = {"x", "y", "z"};
    for (int k = 0; k < 3; ++k)
      x << "        <" << axes[k] << "Minimum type=\"Float\">" << bound(k, true) << "</" << axes[k]
        << "Minimum>\n"
        << "        <" << axes[k] << "Maximum type=\"Float\">" << bound(k, false) << "</" << axes[k]
        << "Maximum>\n";
    x << "      </cartesianBounds>\n";
    if (colour_)
      x << "      <colorLimits type=\"Structure\"><colorRedMinimum type=\"Integer\">0</colorRedMinimum>"
           "<colorRedMaximum type=\"Integer\">65535</colorRedMaximum><colorGreenMinimum "
           "type=\"Integer\">0</colorGreenMinimum>"
           "<colorGreenMaximum type=\"Integer\">65535</colorGreenMaximum><colorBlueMinimum "
           "type=\"Integer\">0</colorBlueMinimum>"
           "<colorBlueMaximum type=\"Integer\">65535</colorBlueMaximum></colorLimits>\n";
    if (intensity_)
      x << "      <intensityLimits type=\"Structure\"><intensityMinimum type=\"Integer\">0</intensityMinimum>"
           "<intensityMaximum type=\"Integer\">65535</intensityMaximum></intensityLimits>\n";
    x << "      <points type=\"CompressedVector\" fileOffset=\"" << kSectionOffset << "\" recordCount=\""
      << written_ << "\">\n"
      << "        <prototype type=\"Structure\">\n";
    const char* cart[3] = {"cartesianX", "cartesianY", "cartesianZ"};
    for (int k = 0; k < 3; ++k)
      x << "          <" << cart[k] << " " << coordinate_field(k, bound(k, true), bound(k, false)) << "/>\n";
    const char* names[7] = {"", "", "", "colorRed", "colorGreen", "colorBlue", "intensity"};
    for (const std::size_t k : order_)
      if (k >= 3) x << "          <" << names[k] << " type=\"Integer\" minimum=\"0\" maximum=\"65535\"/>\n";
    x << "        </prototype>\n"
      << "        <codecs type=\"Vector\" allowHeterogeneousChildren=\"1\"/>\n"
      << "      </points>\n"
      << "    </vectorChild>\n"
      << "  </data3D>\n"
      << "  <images2D type=\"Vector\" allowHeterogeneousChildren=\"1\"/>\n"
      << "</e57Root>\n";
    return x.str();
  }

  AtomicFile out_;
  PageWriter pages_;
  std::uint64_t count_, written_ = 0, data_offset_ = 0;
  E57Layout coordinates_;
  bool colour_ = false, intensity_ = false;
  std::vector<std::string> dropped_;
  std::vector<std::size_t> order_;  // stream ids: 0-2 x, y, z; 3-5 colour; 6 intensity
  std::array<std::vector<std::uint8_t>, 7> streams_;
  std::size_t pending_ = 0;
  double lo_[3] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
                   std::numeric_limits<double>::infinity()};
  double hi_[3] = {-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                   -std::numeric_limits<double>::infinity()};
  std::uint64_t hash_ = 14695981039346656037ull;
};

}  // namespace

std::unique_ptr<ChunkSink> open_e57_sink(const std::string& path, const Cloud& schema, std::uint64_t count,
                                         const Layout& like) {
  return std::make_unique<E57Sink>(path, schema, count, like);
}

std::unique_ptr<ChunkSource> open_e57_source(const std::string& path, std::optional<std::size_t> scan) {
  return std::make_unique<E57Source>(path, scan);
}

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
