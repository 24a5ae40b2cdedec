// Buffered sequential reading of a file, by bytes or by lines, that always knows its position
// (byte offset and line number) so that errors can say where a file went wrong.
//
// It is the one bounded-read helper of the readers: a regular file's size is known, so a claimed
// count can be checked against the bytes that follow; a pipe, FIFO or device has no size, so
// remaining() says "unknown" and every read that a header sizes (read_append, read_to_end) grows
// its buffer only as bytes arrive. No reader allocates for a count it has not checked or read.
#pragma once

#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

namespace lsproj::io {

class ByteReader {
 public:
  static constexpr std::uint64_t kUnknown = std::numeric_limits<std::uint64_t>::max();

  explicit ByteReader(std::string path);  // throws InputError when the file cannot be opened
  ~ByteReader();
  ByteReader(const ByteReader&) = delete;
  ByteReader& operator=(const ByteReader&) = delete;

  const std::string& path() const { return path_; }
  // A regular file's size is known; a pipe's, FIFO's or device's is not.
  bool size_known() const { return regular_; }
  std::uint64_t offset() const { return offset_; }
  // Bytes left in a regular file; kUnknown otherwise (checks "claimed > remaining()" then fail
  // only for what overflows, and the reads below bound the memory by what arrives).
  std::uint64_t remaining() const { return regular_ ? (offset_ < size_ ? size_ - offset_ : 0) : kUnknown; }
  std::uint64_t line_number() const { return line_; }  // lines read so far (the last one's number)

  // Reads exactly n bytes or throws InputError("unexpected end of file while reading <what>").
  void read_exact(void* dst, std::size_t n, const char* what);
  // Appends exactly n bytes to out, growing it by at most a fixed step beyond the bytes that
  // have arrived, so a lying count costs memory only for the data actually there.
  void read_append(std::vector<std::uint8_t>& out, std::uint64_t n, const char* what);
  // Appends everything up to the end of the file; throws InputError naming `limit` past it.
  void read_to_end(std::vector<std::uint8_t>& out, std::uint64_t limit, const char* what);
  // One byte; false at end of file. peek does not consume it.
  bool get(std::uint8_t& byte);
  bool peek(std::uint8_t& byte);
  // Reads one line without its "\n" or "\r\n"; false at end of file. Throws past max_length
  // before reading further than one buffer beyond it.
  bool read_line(std::string& line, std::size_t max_length = 1 << 20);

 private:
  bool fill();
  std::string path_;
  std::FILE* file_ = nullptr;
  bool regular_ = false;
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
