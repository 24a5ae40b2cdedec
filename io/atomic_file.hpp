// An output file written to a temporary name beside its destination and renamed into place on
// commit, so a failed run never leaves a partial or corrupt file behind.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace lsproj::io {

class AtomicFile {
 public:
  explicit AtomicFile(std::string path);  // throws OutputError when the directory is not writable
  ~AtomicFile();                          // removes the temporary unless committed
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void write(const void* data, std::size_t n);
  void write(std::string_view s) { write(s.data(), s.size()); }
  // Overwrites bytes already written at `offset` (a header completed at the end), then returns to the end.
  void rewrite_at(std::uint64_t offset, const void* data, std::size_t n);
  void commit();  // flush, close, rename; throws OutputError
  const std::string& path() const { return path_; }

 private:
  std::string path_, temp_;
  std::FILE* file_ = nullptr;
  bool committed_ = false;
};

// Removes the temporary files of every AtomicFile still open. Async-signal-safe: a program's
// SIGINT/SIGTERM handler calls it so that an interrupted run leaves nothing behind either.
void remove_open_temporaries() noexcept;

}  // namespace lsproj::io
