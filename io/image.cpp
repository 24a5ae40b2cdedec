#include "io/image.hpp"

#include <lsproj/errors.hpp>
#include "io/atomic_file.hpp"
#include "io/byte_reader.hpp"
#include "io/format.hpp"

#include <png.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <csetjmp>

namespace lsproj::io {

namespace {

constexpr std::uint64_t kMaxPixels = std::uint64_t{1} << 26;  // 8192 x 8192
constexpr std::uint64_t kMaxSide = std::uint64_t{1} << 20;
constexpr std::uint64_t kMaxPgmHeader = 1 << 16;  // bytes before the pixels, comments included
constexpr std::uint64_t kMaxPngBytes = std::uint64_t{256} << 20;
// What libpng may allocate for one chunk it keeps: the palette and transparency take 768 and 256
// bytes; every larger chunk the reader keeps is image data, which libpng streams.
constexpr png_alloc_size_t kMaxPngChunkBytes = 1 << 20;
// Deflate cannot expand a byte into more than 1032 (its longest match, 258 bytes, coded in 2 bits);
// an image that claims more raw bytes than that of the file's size is a lie told before any
// pixel arrives.
constexpr std::uint64_t kDeflateRatio = 1032;
static_assert(sizeof(Rgb) == 3, "PNG rows are written straight from the pixel array");

std::string extension_of(const std::string& path) {
  const auto dot = path.find_last_of('.');
  std::string e = dot == std::string::npos ? "" : path.substr(dot + 1);
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

void check_size(const std::string& path, std::uint64_t w, std::uint64_t h) {
  if (w == 0 || h == 0 || w > kMaxSide || h > kMaxSide || w * h > kMaxPixels)
    throw InputError(path, "header",
                     "image size " + std::to_string(w) + " x " + std::to_string(h) + " out of range (1.." +
                         std::to_string(kMaxSide) + " a side, at most " + std::to_string(kMaxPixels) +
                         " pixels)");
}

// PGM's header tokens: decimal numbers between whitespace and '#' comments.
class PgmTokens {
 public:
  explicit PgmTokens(ByteReader& in) : in_(in) {}

  std::uint64_t number(const char* what) {
    skip();
    const std::uint64_t start = in_.offset();
    std::uint64_t v = 0;
    std::uint8_t c;
    while (in_.peek(c) && std::isdigit(c) && in_.offset() - start < 12) {
      v = v * 10 + (c - '0');
      in_.get(c);
    }
    if (in_.offset() == start)
      throw InputError(in_.path(), "byte " + std::to_string(start), std::string("expected the ") + what);
    return v;
  }

  // Past the header (the pixels of a P2 file) the header's length limit no longer applies.
  void end_header() { header_ = false; }

  bool at_end() {
    skip();
    std::uint8_t c;
    return !in_.peek(c);
  }

 private:
  void skip() {
    std::uint8_t c;
    bool comment = false;
    while (in_.peek(c)) {
      if (header_ && in_.offset() > kMaxPgmHeader)
        throw InputError(in_.path(), "byte " + std::to_string(in_.offset()),
                         "PGM header longer than the limit of " + std::to_string(kMaxPgmHeader) + " bytes");
      if (comment || std::isspace(c) || c == '#') {
        in_.get(c);
        comment = comment ? c != '\n' : c == '#';
      } else {
        break;
      }
    }
  }

  ByteReader& in_;
  bool header_ = true;
};

// PGM: "P2" or "P5", width, height, maxval (1..65535), '#' comments between header tokens.
GreyImage read_pgm(const std::string& path) {
  ByteReader in(path);
  std::uint8_t p = 0, kind = 0;
  if (!in.get(p) || !in.get(kind) || p != 'P' || (kind != '2' && kind != '5'))
    throw InputError(path, "header", "not a PGM file (P2 or P5)");
  PgmTokens tokens(in);
  const std::uint64_t w = tokens.number("width"), h = tokens.number("height"),
                      maxval = tokens.number("maximum grey value");
  check_size(path, w, h);
  if (maxval == 0 || maxval > 65535)
    throw InputError(path, "header", "maximum grey value " + std::to_string(maxval) + " not in 1..65535");
  tokens.end_header();
  GreyImage g;
  g.width = static_cast<int>(w);
  g.height = static_cast<int>(h);
  g.max_value = static_cast<int>(maxval);
  const std::size_t n = w * h;
  if (kind == '5') {
    std::uint8_t c = 0;
    if (!in.get(c) || !std::isspace(c))
      throw InputError(path, "byte " + std::to_string(in.offset()),
                       "expected one whitespace byte before the pixels");
    const std::size_t bytes = maxval > 255 ? 2 : 1;
    if (n * bytes > in.remaining())
      throw InputError(path, "byte " + std::to_string(in.offset()),
                       "truncated: " + std::to_string(n) + " pixels need " + std::to_string(n * bytes) +
                           " bytes, " + std::to_string(in.remaining()) + " follow");
    std::vector<std::uint8_t> raw;
    in.read_append(raw, n * bytes, "the pixels");
    g.pixel.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      g.pixel[i] = static_cast<std::uint16_t>(bytes == 2 ? (raw[2 * i] << 8 | raw[2 * i + 1]) : raw[i]);
  } else {
    if (in.size_known())
      g.pixel.reserve(std::min<std::uint64_t>(n, in.remaining() / 2));  // a pixel takes 2 bytes or more
    for (std::size_t i = 0; i < n; ++i) {
      if (tokens.at_end())
        throw InputError(path, "pixel " + std::to_string(i), "truncated: fewer pixels than width x height");
      const std::uint64_t v = tokens.number("grey value");
      if (v > maxval)
        throw InputError(path, "pixel " + std::to_string(i),
                         "grey value " + std::to_string(v) + " above the maximum");
      g.pixel.push_back(static_cast<std::uint16_t>(v));
    }
  }
  for (auto& v : g.pixel)
    if (v > maxval)
      throw InputError(path, "pixels", "a grey value exceeds the maximum " + std::to_string(maxval));
  return g;
}

struct PngReadState {
  const std::vector<std::uint8_t>* data;
  std::size_t pos = 0;
  std::string path, error;
};

GreyImage read_png(const std::string& path) {
  ByteReader in(path);
  std::vector<std::uint8_t> data(8);
  if (in.remaining() < 8) throw InputError(path, "header", "not a PNG file");
  in.read_exact(data.data(), 8, "the PNG signature");
  if (png_sig_cmp(data.data(), 0, 8)) throw InputError(path, "header", "not a PNG file");
  in.read_to_end(data, kMaxPngBytes, "the PNG file");
  PngReadState st{&data, 0, path, ""};
  png_structp png = png_create_read_struct(
      PNG_LIBPNG_VER_STRING, &st,
      [](png_structp p, png_const_charp msg) {
        auto* st = static_cast<PngReadState*>(png_get_error_ptr(p));
        if (st->error.empty()) st->error = msg;  // a reader's own message comes first
        png_longjmp(p, 1);
      },
      [](png_structp, png_const_charp) {});
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    throw InputError(path, "", "out of memory reading the PNG");
  }
  GreyImage g;
  std::vector<png_bytep> rows;  // declared before setjmp: a libpng error longjmps back here
  std::vector<png_byte> buffer;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw InputError(path, "", "bad PNG: " + st.error);
  }
  png_set_read_fn(png, &st, [](png_structp p, png_bytep out, png_size_t n) {
    auto* s = static_cast<PngReadState*>(png_get_io_ptr(p));
    if (s->data->size() - s->pos < n) {
      // png_error longjmps: nothing with a destructor may be alive in this frame when it does.
      s->error = "truncated at byte " + std::to_string(s->data->size());
      png_error(p, "truncated");
    }
    std::copy_n(s->data->data() + s->pos, n, out);
    s->pos += n;
  });
  png_set_user_limits(png, 1 << 20, 1 << 20);
  // Ancillary chunks (text, ICC profiles, ...) are not used: skipped unread, and whatever libpng
  // still allocates for one chunk bounded, so a chunk that claims gigabytes costs none.
  png_set_keep_unknown_chunks(png, PNG_HANDLE_CHUNK_NEVER, nullptr, 0);
  static constexpr png_byte kSkipped[] = "tEXt\0zTXt\0iTXt\0iCCP\0sPLT\0eXIf";
  png_set_keep_unknown_chunks(png, PNG_HANDLE_CHUNK_NEVER, kSkipped, 6);
  png_set_chunk_cache_max(png, 64);
  png_set_chunk_malloc_max(png, kMaxPngChunkBytes);
  png_read_info(png, info);
  const png_uint_32 w = png_get_image_width(png, info), h = png_get_image_height(png, info);
  if (w == 0 || h == 0 || w > kMaxSide || h > kMaxSide || std::uint64_t{w} * h > kMaxPixels) {
    st.error = "image size " + std::to_string(w) + " x " + std::to_string(h) + " out of range (1.." +
               std::to_string(kMaxSide) + " a side, at most " + std::to_string(kMaxPixels) + " pixels)";
    png_error(png, "image too large");
  }
  if ((std::uint64_t{png_get_rowbytes(png, info)} + 1) * h > kDeflateRatio * data.size() + 65536) {
    st.error = std::to_string(w) + " x " + std::to_string(h) + " pixels claimed, more than the file's " +
               std::to_string(data.size()) + " bytes of compressed data can hold";
    png_error(png, "image larger than its data");
  }
  const int colour = png_get_color_type(png, info);
  if (colour == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (colour == PNG_COLOR_TYPE_GRAY && png_get_bit_depth(png, info) < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
  png_set_strip_alpha(png);
  if (colour & PNG_COLOR_MASK_COLOR || colour == PNG_COLOR_TYPE_PALETTE)
    png_set_rgb_to_gray_fixed(png, 1, -1, -1);
  png_set_swap(png);  // 16-bit samples in host (little-endian) order
  png_read_update_info(png, info);
  const int depth = png_get_bit_depth(png, info);
  const std::size_t row_bytes = png_get_rowbytes(png, info);
  buffer.resize(row_bytes * h);
  rows.resize(h);
  for (png_uint_32 y = 0; y < h; ++y) rows[y] = buffer.data() + y * row_bytes;
  png_read_image(png, rows.data());
  png_destroy_read_struct(&png, &info, nullptr);
  g.width = static_cast<int>(w);
  g.height = static_cast<int>(h);
  g.max_value = depth == 16 ? 65535 : 255;
  g.pixel.resize(std::size_t{w} * h);
  for (std::size_t i = 0; i < g.pixel.size(); ++i)
    g.pixel[i] = depth == 16 ? static_cast<std::uint16_t>(buffer[2 * i] | buffer[2 * i + 1] << 8) : buffer[i];
  return g;
}

}  // namespace

GreyImage read_grey_image(const std::string& path) {
  const std::string e = extension_of(path);
  if (e == "pgm") return read_pgm(path);
  if (e == "png") return read_png(path);
  throw InputError(path, "", "unknown image extension '." + e + "' (known: .pgm, .png)");
}

Cloud image_cloud(const GreyImage& g, double threshold, bool boundary_only) {
  Cloud c;
  auto on = [&](int x, int y) {
    return x >= 0 && y >= 0 && x < g.width && y < g.height && g.at(x, y) >= threshold;
  };
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      if (!on(x, y)) continue;
      if (boundary_only && on(x - 1, y) && on(x + 1, y) && on(x, y - 1) && on(x, y + 1)) continue;
      c.push_point(x, y, 0.0);
    }
  return c;
}

Picture::Picture(int width, int height, Rgb background)
    : width_(width), height_(height), pixels_(static_cast<std::size_t>(width) * height, background) {}

Picture Picture::from_grey(const GreyImage& g) {
  Picture p(g.width, g.height);
  for (std::size_t i = 0; i < g.pixel.size(); ++i) {
    const auto v = static_cast<std::uint8_t>(std::lround(255.0 * g.pixel[i] / g.max_value));
    p.pixels_[i] = {v, v, v};
  }
  return p;
}

void Picture::set(int x, int y, Rgb c) {
  if (x >= 0 && y >= 0 && x < width_ && y < height_) pixels_[static_cast<std::size_t>(y) * width_ + x] = c;
}

void Picture::dot(double x, double y, double radius, Rgb colour) {
  const int r = static_cast<int>(std::ceil(radius));
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx)
      if (dx * dx + dy * dy <= radius * radius + 0.25)
        set(static_cast<int>(std::lround(x)) + dx, static_cast<int>(std::lround(y)) + dy, colour);
}

void Picture::line(double x0, double y0, double x1, double y1, double thickness, Rgb colour) {
  const double len = std::hypot(x1 - x0, y1 - y0);
  if (!std::isfinite(len)) return;
  const int steps = std::max(1, static_cast<int>(std::min(len * 2, 1e6)));
  for (int k = 0; k <= steps; ++k) {
    const double t = static_cast<double>(k) / steps;
    dot(x0 + t * (x1 - x0), y0 + t * (y1 - y0), thickness / 2, colour);
  }
}

std::string Picture::png() const {
  std::string bytes;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!info) throw std::runtime_error("cannot start the PNG encoder");
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw std::runtime_error("PNG encoding failed");
  }
  png_set_write_fn(
      png, &bytes,
      [](png_structp p, png_bytep d, png_size_t n) {
        static_cast<std::string*>(png_get_io_ptr(p))->append(reinterpret_cast<const char*>(d), n);
      },
      [](png_structp) {});
  png_set_IHDR(png, info, static_cast<png_uint_32>(width_), static_cast<png_uint_32>(height_), 8,
               PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < height_; ++y)
    png_write_row(png,
                  reinterpret_cast<png_const_bytep>(pixels_.data() + static_cast<std::size_t>(y) * width_));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return bytes;
}

void Picture::write_png(const std::string& path) const {
  AtomicFile file(path);
  file.write(png());
  file.commit();
}

}  // namespace lsproj::io
