// Storage that starts on a 64-byte boundary (a cache line; one AVX-512 register), for arrays that the runtime's
// Eigen kernels read.
//
// Why: Eigen's vectorised reductions and small matrix products on a Map of unknown alignment do the elements before
// the first aligned one separately, so the rounding of a sum depends on where its array happens to start, i.e. on
// the heap's state (which changes with, say, the length of an output path). With every such array aligned the
// runtime's answers are the same bits whatever the heap looked like (runtime_test AnswersDoNotDependOnTheHeap).
// Plain operator new with an alignment: no Eigen type, so the header is safe in code compiled with other
// instruction sets.
#pragma once
#include <cstddef>
#include <new>
#include <vector>

namespace skelformer::runtime {

template <class T>
struct CacheLineAllocator {
  using value_type = T;
  static constexpr std::align_val_t kAlignment{64};
  CacheLineAllocator() = default;
  template <class U>
  CacheLineAllocator(const CacheLineAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), kAlignment)); }
  void deallocate(T* p, std::size_t) noexcept { ::operator delete(p, kAlignment); }
  template <class U>
  bool operator==(const CacheLineAllocator<U>&) const noexcept { return true; }
  template <class U>
  bool operator!=(const CacheLineAllocator<U>&) const noexcept { return false; }
};

/// A std::vector whose data() is 64-byte aligned.
template <class T>
using AlignedVector = std::vector<T, CacheLineAllocator<T>>;

}  // namespace skelformer::runtime
