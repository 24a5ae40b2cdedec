#include "io/atomic_file.hpp"

#include "io/errors.hpp"

#include <cerrno>
#include <cstring>
#include <sys/stat.h>
#include <unistd.h>

namespace lsproj::io {

namespace {
std::string reason() { return std::strerror(errno); }
}  // namespace

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  temp_ = path_ + ".lsproj-XXXXXX";
  const int fd = ::mkstemp(temp_.data());
  if (fd < 0) throw OutputError(path_, "cannot create output file: " + reason());
  file_ = ::fdopen(fd, "wb");
  if (!file_) {
    const std::string why = reason();
    ::close(fd);
    ::unlink(temp_.c_str());
    throw OutputError(path_, "cannot open output file: " + why);
  }
  std::setvbuf(file_, nullptr, _IOFBF, 1 << 20);
}

AtomicFile::~AtomicFile() {
  if (file_) std::fclose(file_);
  if (!committed_) ::unlink(temp_.c_str());
}

void AtomicFile::write(const void* data, std::size_t n) {
  if (n && std::fwrite(data, 1, n, file_) != n) throw OutputError(path_, "write failed: " + reason());
}

void AtomicFile::rewrite_at(std::uint64_t offset, const void* data, std::size_t n) {
  if (std::fseek(file_, static_cast<long>(offset), SEEK_SET) != 0) throw OutputError(path_, "seek failed: " + reason());
  write(data, n);
  if (std::fseek(file_, 0, SEEK_END) != 0) throw OutputError(path_, "seek failed: " + reason());
}

void AtomicFile::commit() {
  if (std::fflush(file_) != 0) throw OutputError(path_, "write failed: " + reason());
  // Default umask permissions rather than mkstemp's 0600: the output is an ordinary file.
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::fchmod(::fileno(file_), 0666 & ~mask);
  const int rc = std::fclose(file_);
  file_ = nullptr;
  if (rc != 0) throw OutputError(path_, "write failed: " + reason());
  if (std::rename(temp_.c_str(), path_.c_str()) != 0) throw OutputError(path_, "cannot rename into place: " + reason());
  committed_ = true;
}

void write_file_atomically(const std::string& path, std::string_view contents) {
  AtomicFile f(path);
  f.write(contents);
  f.commit();
}

}  // namespace lsproj::io
