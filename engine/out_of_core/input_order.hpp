// Records produced in another order (the index's, a spatial sort's) handed back in input order,
// read sequentially, with a bounded number in memory: bucketed by input index through a temporary
// file, each bucket's region of the file fixed (it holds exactly its indices' records).
#pragma once

#include "engine/out_of_core/temp_storage.hpp"

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace lsproj {

class InputOrder {
 public:
  // The buckets' write buffers together, at most (4 KiB each at least).
  static constexpr std::size_t kWriterBytes = std::size_t{4} << 20;
  // n records of record_bytes each, at most per_bucket of them in memory at once; where one bucket
  // holds them all they go to memory directly.
  InputOrder(std::size_t n, std::size_t record_bytes, std::size_t per_bucket, const std::string& temp_dir);
  // The record of input index `id`: once per index, from one thread.
  void put(std::size_t id, const void* record);
  // Ends the puts (flushes the buckets).
  void finish();
  // The record of input index i (valid until the next call); calls go through the indices in
  // increasing order, so each bucket is read once.
  const void* at(std::size_t i);
  std::size_t size() const { return n_; }

 private:
  void load(std::size_t bucket);
  std::size_t n_, bytes_, per_, buckets_, loaded_ = static_cast<std::size_t>(-1);
  TempFile file_;
  std::vector<std::unique_ptr<TempWriter>> writers_;
  std::vector<std::uint8_t> slots_;  // the loaded bucket's records, by index
};

}  // namespace lsproj
