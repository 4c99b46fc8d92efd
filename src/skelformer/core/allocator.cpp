#include "skelformer/core/allocator.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace skelformer {

bool keep_freed_memory(std::size_t keep_bytes) {
#if defined(__GLIBC__)
  // M_MMAP_THRESHOLD's largest accepted value is HEAP_MAX_SIZE / 2 (32 MB with 64-bit pointers); setting it
  // also turns off glibc's own adjustment of the threshold.
  constexpr int kMaxMmapThreshold = 32 * 1024 * 1024;
  const int keep = keep_bytes > static_cast<std::size_t>(1) << 30 ? 1 << 30 : static_cast<int>(keep_bytes);
  const bool ok_mmap = mallopt(M_MMAP_THRESHOLD, kMaxMmapThreshold) == 1;
  const bool ok_trim = mallopt(M_TRIM_THRESHOLD, keep) == 1;
  return ok_mmap && ok_trim;
#else
  (void)keep_bytes;
  return false;
#endif
}

}  // namespace skelformer
