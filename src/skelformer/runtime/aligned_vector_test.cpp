// runtime/aligned_vector.h: every buffer starts on a 64-byte boundary, keeps its contents through growth, and
// freeing blocks of every offset gives back what malloc gave (no crash, no leak under the sanitizers).
#include "skelformer/runtime/aligned_vector.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <memory>

namespace skelformer::runtime {
namespace {

bool aligned(const void* p) { return reinterpret_cast<std::uintptr_t>(p) % 64 == 0; }

TEST(AlignedVector, EveryBufferStartsOnA64ByteBoundary) {
  std::vector<std::unique_ptr<char[]>> shift;  // blocks of odd sizes between the vectors
  std::vector<AlignedVector<float>> held;
  for (int n = 1; n <= 300; n += 7) {
    shift.emplace_back(new char[n]);
    AlignedVector<float> v(n, 1.5f);
    EXPECT_TRUE(aligned(v.data())) << n;
    held.push_back(std::move(v));
  }
  AlignedVector<double> d;
  for (int i = 0; i < 5000; ++i) {
    d.push_back(i);
    ASSERT_TRUE(aligned(d.data())) << i;
  }
  for (int i = 0; i < 5000; ++i) ASSERT_EQ(d[i], i);  // the growth kept the values
}

TEST(AlignedVector, ImpossibleSizesThrowBadAlloc) {
  CacheLineAllocator<double> a;
  EXPECT_THROW(a.allocate(static_cast<std::size_t>(-1) / 4), std::bad_alloc);
}

}  // namespace
}  // namespace skelformer::runtime
