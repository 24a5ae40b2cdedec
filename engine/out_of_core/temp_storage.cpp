#include "engine/out_of_core/temp_storage.hpp"

#include <lsproj/errors.hpp>

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <utility>

namespace lsproj {

namespace {

std::atomic<std::uint64_t> g_written{0}, g_read{0};

[[noreturn]] void fail(const std::string& dir, const std::string& what, int err) {
  throw OutputError(dir,
                    "temporary space: " + what + ": " + std::strerror(err) +
                        (err == ENOSPC ? " (free space there, or give another directory with --temp)" : ""));
}

// An unlinked file in dir: O_TMPFILE where the file system has it, else a named file removed at once.
int open_unlinked(const std::string& dir) {
  int fd = ::open(dir.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
  if (fd >= 0) return fd;
  std::string name = (std::filesystem::path(dir) / ".lsproj-XXXXXX").string();
  fd = ::mkostemp(name.data(), O_CLOEXEC);
  if (fd < 0) fail(dir, "cannot create a file", errno);
  ::unlink(name.c_str());
  return fd;
}

}  // namespace

TempTraffic temp_traffic() {
  return {g_written.load(), g_read.load()};
}

TempFile::TempFile(const std::string& dir, std::uint64_t bytes) : dir_(dir), fd_(open_unlinked(dir)) {
  try {
    reserve(bytes);
  } catch (...) {
    ::close(fd_);
    throw;
  }
}

void TempFile::reserve(std::uint64_t bytes) {
  if (bytes <= bytes_) return;
  const int err = ::posix_fallocate(fd_, static_cast<off_t>(bytes_), static_cast<off_t>(bytes - bytes_));
  if (err != 0) fail(dir_, "cannot reserve " + std::to_string((bytes - bytes_) >> 20) + " MiB more", err);
  bytes_ = bytes;
}

TempFile::~TempFile() {
  if (fd_ >= 0) ::close(fd_);
}

TempFile::TempFile(TempFile&& o) noexcept
    : dir_(std::move(o.dir_)), fd_(std::exchange(o.fd_, -1)), bytes_(std::exchange(o.bytes_, 0)) {}

TempFile& TempFile::operator=(TempFile&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    dir_ = std::move(o.dir_);
    fd_ = std::exchange(o.fd_, -1);
    bytes_ = std::exchange(o.bytes_, 0);
  }
  return *this;
}

void TempFile::write_at(std::uint64_t offset, const void* data, std::size_t n) const {
  const auto* p = static_cast<const char*>(data);
  g_written += n;
  while (n > 0) {
    const ssize_t w = ::pwrite(fd_, p, n, static_cast<off_t>(offset));
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) fail(dir_, "cannot write", w < 0 ? errno : EIO);
    p += w;
    n -= static_cast<std::size_t>(w);
    offset += static_cast<std::uint64_t>(w);
  }
}

void TempFile::read_at(std::uint64_t offset, void* data, std::size_t n) const {
  auto* p = static_cast<char*>(data);
  g_read += n;
  while (n > 0) {
    const ssize_t r = ::pread(fd_, p, n, static_cast<off_t>(offset));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) fail(dir_, "cannot read back", r < 0 ? errno : EIO);
    p += r;
    n -= static_cast<std::size_t>(r);
    offset += static_cast<std::uint64_t>(r);
  }
}

MappedBuffer::MappedBuffer(const std::string& dir, std::uint64_t bytes)
    : MappedBuffer(TempFile(dir, bytes), bytes) {
  g_written += bytes;  // a fresh column: every byte of it is written once
}

MappedBuffer::MappedBuffer(TempFile file, std::uint64_t bytes) : file_(std::move(file)), bytes_(bytes) {
  if (bytes == 0) return;
  file_.reserve(bytes);
  data_ = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED, file_.fd(), 0);
  if (data_ == MAP_FAILED) {
    data_ = nullptr;
    fail(file_.dir(), "cannot map " + std::to_string(bytes >> 20) + " MiB", errno);
  }
}

MappedBuffer MappedBuffer::read_only(const std::string& path) {
  MappedBuffer m;
  m.named_fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (m.named_fd_ < 0) throw InputError(path, "", std::string("cannot open: ") + std::strerror(errno));
  const off_t size = ::lseek(m.named_fd_, 0, SEEK_END);
  if (size < 0) throw InputError(path, "", std::string("cannot read: ") + std::strerror(errno));
  m.bytes_ = static_cast<std::uint64_t>(size);
  if (m.bytes_ == 0) return m;
  m.data_ = ::mmap(nullptr, m.bytes_, PROT_READ, MAP_SHARED, m.named_fd_, 0);
  if (m.data_ == MAP_FAILED) {
    m.data_ = nullptr;
    throw InputError(path, "", std::string("cannot map: ") + std::strerror(errno));
  }
  return m;
}

MappedBuffer::~MappedBuffer() {
  if (data_) ::munmap(data_, bytes_);
  if (named_fd_ >= 0) ::close(named_fd_);
}

MappedBuffer::MappedBuffer(MappedBuffer&& o) noexcept
    : file_(std::move(o.file_)),
      named_fd_(std::exchange(o.named_fd_, -1)),
      data_(std::exchange(o.data_, nullptr)),
      bytes_(std::exchange(o.bytes_, 0)) {}

MappedBuffer& MappedBuffer::operator=(MappedBuffer&& o) noexcept {
  if (this != &o) {
    if (data_) ::munmap(data_, bytes_);
    if (named_fd_ >= 0) ::close(named_fd_);
    file_ = std::move(o.file_);
    named_fd_ = std::exchange(o.named_fd_, -1);
    data_ = std::exchange(o.data_, nullptr);
    bytes_ = std::exchange(o.bytes_, 0);
  }
  return *this;
}

void MappedBuffer::release() const {
  if (data_) ::madvise(data_, bytes_, MADV_DONTNEED);
}

std::size_t resident_pages(const void* from, const void* to) {
  static const auto page = static_cast<std::uintptr_t>(::sysconf(_SC_PAGESIZE));
  const auto lo = (reinterpret_cast<std::uintptr_t>(from) + page - 1) / page * page,
             hi = reinterpret_cast<std::uintptr_t>(to) / page * page;
  if (hi <= lo) return 0;
  std::vector<unsigned char> in_core((hi - lo) / page);
  if (::mincore(reinterpret_cast<void*>(lo), hi - lo, in_core.data()) != 0) return 0;
  return static_cast<std::size_t>(
      std::count_if(in_core.begin(), in_core.end(), [](unsigned char c) { return c & 1; }));
}

TempWriter::TempWriter(TempFile& file, std::uint64_t offset, std::size_t buffer_bytes)
    : file_(&file), offset_(offset), buffer_(buffer_bytes) {}

void TempWriter::append(const void* data, std::size_t n) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  while (n > 0) {
    const std::size_t take = std::min(n, buffer_.size() - used_);
    std::memcpy(buffer_.data() + used_, p, take);
    used_ += take;
    p += take;
    n -= take;
    if (used_ == buffer_.size()) flush();
  }
}

void TempWriter::flush() {
  if (used_ == 0) return;
  if (offset_ + used_ > file_->size())  // grow by half again, at least 64 MiB
    file_->reserve(
        std::max(offset_ + used_, file_->size() + std::max<std::uint64_t>(file_->size() / 2, 64 << 20)));
  file_->write_at(offset_, buffer_.data(), used_);
  offset_ += used_;
  used_ = 0;
}

void write_whole_file(const std::string& path, const void* data, std::uint64_t bytes,
                      const std::function<void()>& release) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw OutputError(path, std::string("cannot create: ") + std::strerror(errno));
  constexpr std::uint64_t kPiece = std::uint64_t{64} << 20;
  const auto* p = static_cast<const char*>(data);
  for (std::uint64_t at = 0; at < bytes; at += kPiece) {
    const std::size_t n = static_cast<std::size_t>(std::min(kPiece, bytes - at));
    if (std::fwrite(p + at, 1, n, f) != n) {
      const int err = errno;
      std::fclose(f);
      throw OutputError(path, std::string("cannot write: ") + std::strerror(err));
    }
    if (release) release();
  }
  if (std::fclose(f) != 0) throw OutputError(path, std::string("cannot write: ") + std::strerror(errno));
}

std::string temp_dir_for(const std::string& temp_option, const std::string& output_path) {
  if (!temp_option.empty()) return temp_option;
  const std::filesystem::path parent = std::filesystem::path(output_path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

}  // namespace lsproj
