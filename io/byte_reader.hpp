// Buffered sequential reading of a file, by bytes or by lines, that always knows its position
// (byte offset and line number) so that errors can say where a file went wrong.
#pragma once

#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace lsproj::io {

class ByteReader {
 public:
  explicit ByteReader(std::string path);  // throws InputError when the file cannot be opened
  ~ByteReader();
  ByteReader(const ByteReader&) = delete;
  ByteReader& operator=(const ByteReader&) = delete;

  const std::string& path() const { return path_; }
  std::uint64_t size() const { return size_; }
  std::uint64_t offset() const { return offset_; }
  std::uint64_t remaining() const { return size_ - offset_; }
  std::uint64_t line_number() const { return line_; }  // lines read so far (the last one's number)

  // Reads exactly n bytes or throws InputError("unexpected end of file while reading <what>").
  void read_exact(void* dst, std::size_t n, const char* what);
  // Reads one line without its "\n" or "\r\n"; false at end of file. Throws past max_length.
  bool read_line(std::string& line, std::size_t max_length = 1 << 20);
  void seek(std::uint64_t offset);

 private:
  bool fill();
  std::string path_;
  std::FILE* file_ = nullptr;
  std::uint64_t size_ = 0, offset_ = 0, line_ = 0;
  std::vector<char> buffer_;
  std::size_t pos_ = 0, end_ = 0;
};

// Little/big-endian loads and stores of trivially copyable values.
template <class T>
T load(const std::uint8_t* p, bool big_endian) {
  std::uint8_t tmp[sizeof(T)];
  std::memcpy(tmp, p, sizeof(T));
  if (big_endian != (std::endian::native == std::endian::big))
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(tmp[i], tmp[sizeof(T) - 1 - i]);
  T v;
  std::memcpy(&v, tmp, sizeof(T));
  return v;
}

template <class T>
void store(std::uint8_t* p, T v, bool big_endian) {
  std::memcpy(p, &v, sizeof(T));
  if (big_endian != (std::endian::native == std::endian::big))
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(p[i], p[sizeof(T) - 1 - i]);
}

// Reverses the bytes of each of `count` values of `width` bytes in place.
inline void swap_each(std::uint8_t* p, std::size_t width, std::size_t count) {
  for (std::size_t k = 0; k < count; ++k, p += width)
    for (std::size_t i = 0; i < width / 2; ++i) std::swap(p[i], p[width - 1 - i]);
}

}  // namespace lsproj::io
