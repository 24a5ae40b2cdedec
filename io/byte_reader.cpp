#include "io/byte_reader.hpp"

#include "io/errors.hpp"

#include <cerrno>
#include <sys/stat.h>

namespace lsproj::io {

ByteReader::ByteReader(std::string path) : path_(std::move(path)), buffer_(1 << 20) {
  struct stat st {};
  if (::stat(path_.c_str(), &st) != 0) throw InputError(path_, "", std::string("cannot open: ") + std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw InputError(path_, "", "is a directory, not a file");
  file_ = std::fopen(path_.c_str(), "rb");
  if (!file_) throw InputError(path_, "", std::string("cannot open: ") + std::strerror(errno));
  size_ = static_cast<std::uint64_t>(st.st_size);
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
      throw InputError(path_, "byte " + std::to_string(offset_), std::string("unexpected end of file while reading ") + what);
    const std::size_t take = std::min(n, end_ - pos_);
    std::memcpy(out, buffer_.data() + pos_, take);
    out += take;
    pos_ += take;
    offset_ += take;
    n -= take;
  }
}

bool ByteReader::read_line(std::string& line, std::size_t max_length) {
  line.clear();
  bool any = false;
  while (fill()) {
    any = true;
    const char* start = buffer_.data() + pos_;
    const auto* nl = static_cast<const char*>(std::memchr(start, '\n', end_ - pos_));
    const std::size_t take = nl ? static_cast<std::size_t>(nl - start) : end_ - pos_;
    line.append(start, take);
    pos_ += take + (nl ? 1 : 0);
    offset_ += take + (nl ? 1 : 0);
    if (line.size() > max_length)
      throw InputError(path_, "line " + std::to_string(line_ + 1), "line longer than " + std::to_string(max_length) + " bytes");
    if (nl) break;
  }
  if (!any) return false;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  ++line_;
  return true;
}

void ByteReader::seek(std::uint64_t offset) {
  if (std::fseek(file_, static_cast<long>(offset), SEEK_SET) != 0)
    throw InputError(path_, "byte " + std::to_string(offset), "cannot seek");
  offset_ = offset;
  pos_ = end_ = 0;
}

}  // namespace lsproj::io
