// Temporary storage of out-of-core jobs: files under a directory (--temp) that are unlinked as soon
// as they are created, so nothing is left behind whatever ends the process (success, an error,
// SIGINT, SIGTERM or SIGKILL), with their space reserved up front so that a full disk is a clear
// error (OutputError, exit 4) and never a SIGBUS on a mapped page.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

namespace lsproj {

// Bytes written to and read back from temporary files by this process (all threads).
struct TempTraffic {
  std::uint64_t written = 0, read = 0;
};
TempTraffic temp_traffic();

// A temporary file under `dir`, read and written by offset, its space reserved as it grows.
class TempFile {
 public:
  TempFile() = default;
  TempFile(const std::string& dir, std::uint64_t bytes);  // throws OutputError (no space, no directory)
  // Reserves space up to `bytes` (a no-op where it is reserved already).
  void reserve(std::uint64_t bytes);
  ~TempFile();
  TempFile(TempFile&& o) noexcept;
  TempFile& operator=(TempFile&& o) noexcept;
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;

  std::uint64_t size() const { return bytes_; }
  void write_at(std::uint64_t offset, const void* data, std::size_t n) const;
  void read_at(std::uint64_t offset, void* data, std::size_t n) const;
  int fd() const { return fd_; }
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  int fd_ = -1;
  std::uint64_t bytes_ = 0;
};

// A temporary file mapped into memory (shared: what is written reaches the file). release() drops
// the resident pages (the data stays in the file and the page cache), which is how an out-of-core
// job keeps its resident set within the budget while it walks the data.
class MappedBuffer {
 public:
  MappedBuffer() = default;
  MappedBuffer(const std::string& dir, std::uint64_t bytes);
  MappedBuffer(TempFile file, std::uint64_t bytes);  // the file's first `bytes` (already written)
  // A named file mapped read-only (as<T> must then only be read); throws InputError.
  static MappedBuffer read_only(const std::string& path);
  ~MappedBuffer();
  MappedBuffer(MappedBuffer&& o) noexcept;
  MappedBuffer& operator=(MappedBuffer&& o) noexcept;
  MappedBuffer(const MappedBuffer&) = delete;
  MappedBuffer& operator=(const MappedBuffer&) = delete;

  void* data() const { return data_; }
  std::uint64_t size() const { return bytes_; }
  void release() const;
  // The file's bytes by offset, without faulting pages into the mapping (a temporary file's only).
  const TempFile& file() const { return file_; }
  template <class T>
  std::span<T> as(std::size_t count) const {
    return {static_cast<T*>(data_), count};
  }

 private:
  TempFile file_;
  int named_fd_ = -1;  // read_only(): the named file's descriptor
  void* data_ = nullptr;
  std::uint64_t bytes_ = 0;
};

// Resident pages among the whole pages within the mapped bytes [from, to) (0 where none is mapped).
std::size_t resident_pages(const void* from, const void* to);

// Buffered sequential writing into a TempFile from an offset on (growing its reserved space).
class TempWriter {
 public:
  TempWriter(TempFile& file, std::uint64_t offset, std::size_t buffer_bytes = std::size_t{1} << 20);
  ~TempWriter() = default;  // flush() must be called: a destructor cannot report a failed write
  void append(const void* data, std::size_t n);
  void flush();

 private:
  TempFile* file_;
  std::uint64_t offset_;
  std::vector<std::uint8_t> buffer_;
  std::size_t used_ = 0;
};

// Writes `bytes` from `data` to a new file at `path` (replacing it) in pieces, calling release() after
// each (a mapped source drops its pages); throws OutputError.
void write_whole_file(const std::string& path, const void* data, std::uint64_t bytes,
                      const std::function<void()>& release = {});

// The directory of an out-of-core job's temporaries: --temp, else the output's directory.
std::string temp_dir_for(const std::string& temp_option, const std::string& output_path);

}  // namespace lsproj
