// Grey images in (PGM P2/P5 8- and 16-bit, PNG of any colour type through libpng) and colour
// pictures out (PNG, written atomically), with the few drawing primitives the pictures need.
#pragma once

#include <lsproj/cloud.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace lsproj::io {

struct GreyImage {
  int width = 0, height = 0;
  int max_value = 255;               // 255 or 65535 (PGM: its maxval)
  std::vector<std::uint16_t> pixel;  // row-major, row 0 at the top
  std::uint16_t at(int x, int y) const { return pixel[static_cast<std::size_t>(y) * width + x]; }
};

// Reads .pgm or .png (by extension; colour is converted to grey, alpha dropped). Images over
// 2^28 pixels and headers that claim more data than the file holds are refused (InputError).
GreyImage read_grey_image(const std::string& path);

// The 2-D cloud of an image: a point (column, row, 0) per pixel whose grey value is >= threshold;
// with boundary_only, only those with a 4-neighbour below it (or on the image border).
Cloud image_cloud(const GreyImage& g, double threshold, bool boundary_only = false);

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
};

// An RGB picture for output; drawing clips to the canvas.
class Picture {
 public:
  Picture(int width, int height, Rgb background = {255, 255, 255});
  static Picture from_grey(const GreyImage& g);  // scaled to 0..255
  int width() const { return width_; }
  int height() const { return height_; }
  Rgb at(int x, int y) const { return pixels_[static_cast<std::size_t>(y) * width_ + x]; }
  void dot(double x, double y, double radius, Rgb colour);
  void line(double x0, double y0, double x1, double y1, double thickness, Rgb colour);
  std::string png() const;                        // the encoded PNG file
  void write_png(const std::string& path) const;  // atomically

 private:
  void set(int x, int y, Rgb c);
  int width_, height_;
  std::vector<Rgb> pixels_;
};

}  // namespace lsproj::io
