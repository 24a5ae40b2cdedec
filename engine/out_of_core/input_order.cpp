#include "engine/out_of_core/input_order.hpp"

#include <algorithm>
#include <cstring>
#include <limits>

namespace lsproj {

namespace {

// A bucket file's entry: the input index's offset in its bucket, then the record.
constexpr std::size_t kIdBytes = sizeof(std::uint32_t);
constexpr std::size_t kReadEntries = std::size_t{1} << 16;  // entries read at a time

}  // namespace

InputOrder::InputOrder(std::size_t n, std::size_t record_bytes, std::size_t per_bucket,
                       const std::string& temp_dir)
    : n_(n),
      bytes_(record_bytes),
      per_(std::clamp<std::size_t>(std::min(per_bucket, n), 1, std::numeric_limits<std::uint32_t>::max())) {
  buckets_ = n_ == 0 ? 0 : (n_ + per_ - 1) / per_;
  if (buckets_ <= 1) {
    slots_.resize(n_ * bytes_);
    loaded_ = 0;
    return;
  }
  const std::size_t entry = kIdBytes + bytes_;
  file_ = TempFile(temp_dir, std::uint64_t{n_} * entry);
  const std::size_t buffer = std::clamp<std::size_t>(kWriterBytes / buckets_, 4096, 65536);
  for (std::size_t b = 0; b < buckets_; ++b)
    writers_.push_back(std::make_unique<TempWriter>(file_, std::uint64_t{b} * per_ * entry, buffer));
}

void InputOrder::put(std::size_t id, const void* record) {
  if (buckets_ <= 1) {
    std::memcpy(slots_.data() + id * bytes_, record, bytes_);
    return;
  }
  TempWriter& w = *writers_[id / per_];
  const auto key = static_cast<std::uint32_t>(id % per_);
  w.append(&key, kIdBytes);
  w.append(record, bytes_);
}

void InputOrder::finish() {
  for (auto& w : writers_) w->flush();
  writers_.clear();
}

void InputOrder::load(std::size_t bucket) {
  const std::size_t first = bucket * per_, count = std::min(per_, n_ - first), entry = kIdBytes + bytes_;
  slots_.resize(count * bytes_);
  std::vector<std::uint8_t> entries(std::min(count, kReadEntries) * entry);
  for (std::size_t at = 0; at < count; at += kReadEntries) {
    const std::size_t m = std::min(kReadEntries, count - at);
    file_.read_at((std::uint64_t{first} + at) * entry, entries.data(), m * entry);
    for (std::size_t k = 0; k < m; ++k) {
      std::uint32_t offset;
      std::memcpy(&offset, entries.data() + k * entry, kIdBytes);
      std::memcpy(slots_.data() + std::size_t{offset} * bytes_, entries.data() + k * entry + kIdBytes,
                  bytes_);
    }
  }
  loaded_ = bucket;
}

const void* InputOrder::at(std::size_t i) {
  const std::size_t bucket = i / per_;
  if (bucket != loaded_) load(bucket);
  return slots_.data() + (i - bucket * per_) * bytes_;
}

}  // namespace lsproj
