// The task-parallel scheduler: projects many queries onto one cloud in fixed-size blocks on a TBB
// arena, one reusable scratch per thread. Results depend on neither thread count nor block size.
#pragma once

#include "engine/cloud.hpp"
#include "engine/lsp.hpp"
#include "engine/params.hpp"

#include <array>
#include <cstddef>
#include <functional>
#include <optional>
#include <vector>

namespace lsproj {

struct RunOptions {
  int threads = 0;               // 0: all hardware threads
  std::size_t block_size = 256;  // queries per task
  // Called about twice a second with (queries done, total), never concurrently, and once at the end.
  std::function<void(std::size_t, std::size_t)> progress;
};

struct RunStats {
  std::array<std::size_t, 3> stops{};  // count per StopReason
  std::size_t iterations_total = 0;
  std::size_t support_total = 0;
};

// Projects every query (LSP, or DP along *direction) onto the cloud; results in query order.
std::vector<Projection> project_queries(const CloudView& cloud, const CloudView& queries,
                                        const ResolvedParams& params,
                                        const std::optional<Vec3>& direction, const RunOptions& options);

RunStats summarize(const std::vector<Projection>& results);

}  // namespace lsproj
