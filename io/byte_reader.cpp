#include "io/byte_reader.hpp"

#include <lsproj/errors.hpp>

#include <sys/stat.h>
#include <algorithm>
#include <cerrno>

namespace lsproj::io {

namespace {

constexpr std::size_t kMaxBuffer = 1 << 20;     // a regular file's buffer: at most its size
constexpr std::size_t kStreamBuffer = 1 << 16;  // a pipe's, FIFO's or device's
constexpr std::uint64_t kAppendStep = 1 << 20;  // read_append's growth beyond the bytes arrived

std::string byte_pos(std::uint64_t at) {
  return "byte " + std::to_string(at);
}

}  // namespace

ByteReader::ByteReader(std::string path) : path_(std::move(path)) {
  struct stat st {};
  if (::stat(path_.c_str(), &st) != 0)
    throw InputError(path_, "", std::string("cannot open: ") + std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw InputError(path_, "", "is a directory, not a file");
  file_ = std::fopen(path_.c_str(), "rb");
  if (!file_) throw InputError(path_, "", std::string("cannot open: ") + std::strerror(errno));
  regular_ = S_ISREG(st.st_mode);
  size_ = regular_ ? static_cast<std::uint64_t>(st.st_size) : 0;
  // Small files get small buffers: fuzzing and tests open many.
  buffer_.resize(regular_ ? static_cast<std::size_t>(std::clamp<std::uint64_t>(size_ + 1, 256, kMaxBuffer))
                          : kStreamBuffer);
}

ByteReader::~ByteReader() {
  if (file_) std::fclose(file_);
}

bool ByteReader::fill() {
  if (pos_ < end_) return true;
  pos_ = 0;
  end_ = std::fread(buffer_.data(), 1, buffer_.size(), file_);
  return end_ > 0;
}

void ByteReader::read_exact(void* dst, std::size_t n, const char* what) {
  auto* out = static_cast<std::uint8_t*>(dst);
  while (n > 0) {
    if (!fill())
      throw InputError(path_, byte_pos(offset_), std::string("unexpected end of file while reading ") + what);
    const std::size_t take = std::min(n, end_ - pos_);
    std::memcpy(out, buffer_.data() + pos_, take);
    out += take;
    pos_ += take;
    offset_ += take;
    n -= take;
  }
}

void ByteReader::read_append(std::vector<std::uint8_t>& out, std::uint64_t n, const char* what) {
  if (n > remaining())
    throw InputError(path_, byte_pos(offset_),
                     std::string(what) + " needs " + std::to_string(n) + " bytes but only " +
                         std::to_string(remaining()) + " follow");
  while (n > 0) {
    const auto step = static_cast<std::size_t>(std::min(n, kAppendStep));
    const std::size_t old = out.size();
    out.resize(old + step);
    read_exact(out.data() + old, step, what);
    n -= step;
  }
}

void ByteReader::read_to_end(std::vector<std::uint8_t>& out, std::uint64_t limit, const char* what) {
  std::uint64_t taken = 0;
  while (fill()) {
    const std::size_t take = end_ - pos_;
    if (taken + take > limit)
      throw InputError(
          path_, byte_pos(offset_ + (limit - taken)),
          std::string(what) + " is larger than the limit of " + std::to_string(limit) + " bytes");
    out.insert(out.end(), buffer_.data() + pos_, buffer_.data() + end_);
    taken += take;
    offset_ += take;
    pos_ = end_;
  }
}

bool ByteReader::peek(std::uint8_t& byte) {
  if (!fill()) return false;
  byte = static_cast<std::uint8_t>(buffer_[pos_]);
  return true;
}

bool ByteReader::get(std::uint8_t& byte) {
  if (!peek(byte)) return false;
  ++pos_;
  ++offset_;
  if (byte == '\n') ++line_;
  return true;
}

bool ByteReader::read_line(std::string& line, std::size_t max_length) {
  line.clear();
  bool any = false;
  while (fill()) {
    any = true;
    const char* start = buffer_.data() + pos_;
    const auto* nl = static_cast<const char*>(std::memchr(start, '\n', end_ - pos_));
    const std::size_t take = nl ? static_cast<std::size_t>(nl - start) : end_ - pos_;
    if (line.size() + take > max_length + 1)  // + 1: a "\r" before the "\n"
      throw InputError(path_, "line " + std::to_string(line_ + 1),
                       "line longer than the limit of " + std::to_string(max_length) + " bytes");
    line.append(start, take);
    pos_ += take + (nl ? 1 : 0);
    offset_ += take + (nl ? 1 : 0);
    if (nl) break;
  }
  if (!any) return false;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line.size() > max_length)
    throw InputError(path_, "line " + std::to_string(line_ + 1),
                     "line longer than the limit of " + std::to_string(max_length) + " bytes");
  ++line_;
  return true;
}

}  // namespace lsproj::io
