// The C allocator's settings for tensor work.
//
// LibTorch's CPU tensors come from malloc. glibc serves blocks above its mmap threshold (128 kB at the start,
// raised only as large blocks are freed) with a fresh mmap and gives them back with munmap, so every
// temporary of a batched operator costs page faults and zero-filling in the kernel. `skelformer solve` on
// 4,097 frames spent about a third of its time there (kernel page-fault handling and memset in `perf`).
// Keeping freed memory in the heap lets the next temporary reuse it.
#pragma once

#include <cstddef>

namespace skelformer {

/// Raises glibc's mmap threshold to its maximum (32 MB on 64-bit) and stops trimming the heap below
/// `keep_bytes`, so large temporaries are reused instead of mapped and unmapped each time. Call once at the
/// start of a program, before any threads start. Returns false when the C library refused (or is not glibc).
bool keep_freed_memory(std::size_t keep_bytes = std::size_t{1} << 30);

}  // namespace skelformer
