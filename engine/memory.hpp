// What an in-memory job needs: the model the CLI checks a memory budget against before it builds the
// index, and the machine's physical memory and this process's peak resident set.
#pragma once

#include <cstddef>

namespace lsproj {

// Bytes an in-memory projection job over `points` points needs at its peak: the cloud's columns,
// the index (a reordered copy, its single-precision copy and its node records), the moved columns of
// thinning, and the reader's and per-thread buffers. Fitted to measured peaks (/usr/bin/time -v) of
// `lsproj thin` with a margin; `attribute_bytes` per point are held once more while writing.
// Queries apart from the cloud (project) add their coordinates, their result and its output row.
std::size_t estimated_job_bytes(std::size_t points, std::size_t attribute_bytes, std::size_t queries = 0);

std::size_t physical_memory_bytes();  // 0 where unknown
std::size_t peak_resident_bytes();    // of this process so far
std::size_t major_page_faults();      // of this process so far: pages read from disk into its mappings
// Bytes from "4G", "512M", "1.5T", "100000" (K, M, G, T are powers of 1024); 0 where unparsable.
std::size_t parse_size(const char* text);

}  // namespace lsproj
