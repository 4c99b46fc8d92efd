// The batch split shared by the IK network's inference and training and by detect's cameras
// (detect_videos): one contiguous part of the batch per intra-op thread, each part run whole on its thread with
// single-threaded BLAS (blas_threads.h). Operator-level threading inside such small networks gains little;
// splitting the batch scales with the cores.
// Needs the caller compiled with OpenMP (at::parallel_for is a header template; docs/architecture.md).
#pragma once

#include <ATen/Parallel.h>

#include <algorithm>
#include <cstdint>
#include <exception>
#include <vector>

#include "skelformer/core/blas_threads.h"

namespace skelformer {

/// Splits [0, n) into at most at::get_num_threads() parts of at least `min_part` and calls fn(part, begin, end)
/// for each, in parallel. Returns the number of parts, or 0 when the range is not split (too small, one thread,
/// or already inside a parallel region): then fn was not called. The first exception of a part is rethrown.
template <typename Fn>
int64_t for_each_batch_part(int64_t n, int64_t min_part, const Fn& fn) {
  const int64_t parts = std::min<int64_t>(at::get_num_threads(), n / std::max<int64_t>(1, min_part));
  if (parts <= 1 || at::in_parallel_region()) return 0;
  const int64_t chunk = (n + parts - 1) / parts;
  std::vector<std::exception_ptr> errors(parts);
  BlasThreadsGuard blas(1);
  at::parallel_for(0, parts, 1, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      const int64_t s = i * chunk, e = std::min(n, s + chunk);
      if (s >= e) continue;
      try {
        fn(i, s, e);
      } catch (...) {  // exceptions must not leave an OpenMP region
        errors[i] = std::current_exception();
      }
    }
  });
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  return parts;
}

}  // namespace skelformer
