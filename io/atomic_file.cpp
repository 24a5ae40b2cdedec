#include "io/atomic_file.hpp"

#include <lsproj/errors.hpp>

#include <fcntl.h>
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

// An unnamed file in the output's directory (O_TMPFILE), linked under a name only at commit, so that
// not even SIGKILL leaves a partial file behind; -1 where the file system or /proc cannot do it.
int open_unnamed(const std::string& path) {
  if (::access("/proc/self/fd", X_OK) != 0) return -1;
  const std::string::size_type slash = path.rfind('/');
  const std::string dir = slash == std::string::npos ? "." : slash == 0 ? "/" : path.substr(0, slash);
  return ::open(dir.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666);
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  int fd = open_unnamed(path_);
  if (fd < 0) {
    temp_ = path_ + ".lsproj-XXXXXX";
    fd = ::mkstemp(temp_.data());
  }
  if (fd < 0) throw OutputError(path_, "cannot create output file: " + reason());
  file_ = ::fdopen(fd, "wb");
  if (!file_) {
    const std::string why = reason();
    ::close(fd);
    if (!temp_.empty()) ::unlink(temp_.c_str());
    throw OutputError(path_, "cannot open output file: " + why);
  }
  std::setvbuf(file_, nullptr, _IOFBF, 1 << 20);
  if (!temp_.empty()) track(temp_.c_str());
}

AtomicFile::~AtomicFile() {
  if (file_) std::fclose(file_);
  if (temp_.empty()) return;
  untrack(temp_.c_str());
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
  if (temp_.empty()) {  // unnamed: linked under a fresh temporary name, then renamed like the other
    const std::string fd_path = "/proc/self/fd/" + std::to_string(::fileno(file_));
    for (int attempt = 0; temp_.empty() && attempt < 100; ++attempt) {
      const std::string name =
          path_ + ".lsproj-" + std::to_string(::getpid()) + "-" + std::to_string(attempt);
      if (::linkat(AT_FDCWD, fd_path.c_str(), AT_FDCWD, name.c_str(), AT_SYMLINK_FOLLOW) == 0)
        temp_ = name;
      else if (errno != EEXIST)
        throw OutputError(path_, "cannot name the output file: " + reason());
    }
    if (temp_.empty()) throw OutputError(path_, "cannot name the output file: no free temporary name");
    track(temp_.c_str());
  }
  const int rc = std::fclose(file_);
  file_ = nullptr;
  if (rc != 0) throw OutputError(path_, "write failed: " + reason());
  if (std::rename(temp_.c_str(), path_.c_str()) != 0)
    throw OutputError(path_, "cannot rename into place: " + reason());
  untrack(temp_.c_str());
  committed_ = true;
}

}  // namespace lsproj::io
