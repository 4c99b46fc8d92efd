// Storage that starts on a 64-byte boundary (a cache line; one AVX-512 register), for arrays that the runtime's
// Eigen kernels read.
//
// Why: Eigen's vectorised reductions and small matrix products on a Map of unknown alignment do the elements before
// the first aligned one separately, so the rounding of a sum depends on where its array happens to start, i.e. on
// the heap's state (which changes with, say, the length of an output path). With every such array aligned the
// runtime's answers are the same bits whatever the heap looked like (runtime_test AnswersDoNotDependOnTheHeap).
// No Eigen type, so the header is safe in code compiled with other instruction sets.
#pragma once
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <vector>

namespace skelformer::runtime {

template <class T>
struct CacheLineAllocator {
  using value_type = T;
  static constexpr std::size_t kAlignment = 64;
  CacheLineAllocator() = default;
  template <class U>
  CacheLineAllocator(const CacheLineAllocator<U>&) noexcept {}
  // malloc(bytes + 64) and the offset to the aligned start in the byte before it. Not aligned_alloc: glibc's
  // memalign leaves a freed block unusable for the next request of the same size when the two start at other
  // offsets, and the per-call workspaces then pile up (+19 MB of peak memory in a 4,097-frame solve).
  T* allocate(std::size_t n) {
    if (n > (static_cast<std::size_t>(-1) - kAlignment) / sizeof(T)) throw std::bad_alloc();
    auto* raw = static_cast<unsigned char*>(std::malloc(n * sizeof(T) + kAlignment));
    if (raw == nullptr) throw std::bad_alloc();
    const std::size_t offset = kAlignment - reinterpret_cast<std::uintptr_t>(raw) % kAlignment;  // 1..64
    raw[offset - 1] = static_cast<unsigned char>(offset);
    return reinterpret_cast<T*>(raw + offset);
  }
  void deallocate(T* p, std::size_t) noexcept {
    auto* start = reinterpret_cast<unsigned char*>(p);
    std::free(start - start[-1]);
  }
  template <class U>
  bool operator==(const CacheLineAllocator<U>&) const noexcept { return true; }
  template <class U>
  bool operator!=(const CacheLineAllocator<U>&) const noexcept { return false; }
};

/// A std::vector whose data() is 64-byte aligned.
template <class T>
using AlignedVector = std::vector<T, CacheLineAllocator<T>>;

}  // namespace skelformer::runtime
