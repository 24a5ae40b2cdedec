#include "io/atomic_file.hpp"

#include <lsproj/errors.hpp>

#include <sys/stat.h>
#include <unistd.h>
#include <atomic>
#include <cerrno>
#include <cstring>

namespace lsproj::io {

namespace {
std::string reason() {
  return std::strerror(errno);
}

// Paths of the open temporaries, for remove_open_temporaries (a signal handler may read them).
constexpr std::size_t kSlots = 64;
std::atomic<const char*> open_temporaries[kSlots];

void track(const char* path) {
  for (auto& slot : open_temporaries) {
    const char* empty = nullptr;
    if (slot.compare_exchange_strong(empty, path)) return;
  }
}

void untrack(const char* path) {
  for (auto& slot : open_temporaries) {
    const char* expected = path;
    if (slot.compare_exchange_strong(expected, nullptr)) return;
  }
}
}  // namespace

void remove_open_temporaries() noexcept {
  for (auto& slot : open_temporaries)
    if (const char* p = slot.load()) ::unlink(p);
}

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
  track(temp_.c_str());
}

AtomicFile::~AtomicFile() {
  untrack(temp_.c_str());
  if (file_) std::fclose(file_);
  if (!committed_) ::unlink(temp_.c_str());
}

void AtomicFile::write(const void* data, std::size_t n) {
  if (n && std::fwrite(data, 1, n, file_) != n) throw OutputError(path_, "write failed: " + reason());
}

void AtomicFile::rewrite_at(std::uint64_t offset, const void* data, std::size_t n) {
  if (std::fseek(file_, static_cast<long>(offset), SEEK_SET) != 0)
    throw OutputError(path_, "seek failed: " + reason());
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
  if (std::rename(temp_.c_str(), path_.c_str()) != 0)
    throw OutputError(path_, "cannot rename into place: " + reason());
  untrack(temp_.c_str());
  committed_ = true;
}

}  // namespace lsproj::io
