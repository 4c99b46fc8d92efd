#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "skelformer/core/allocator.h"

namespace skelformer {
namespace {

#if defined(__GLIBC__)
// A 16 MB block (above glibc's default mmap threshold of 128 kB, below the raised 32 MB) comes from the heap,
// not from a fresh mapping, once keep_freed_memory() has run; and freeing it keeps it in the heap.
TEST(Allocator, LargeBlocksComeFromTheHeap) {
  ASSERT_TRUE(keep_freed_memory());
  const std::size_t n = std::size_t{16} << 20;
  const auto mapped_before = mallinfo2().hblkhd;
  auto* p = static_cast<char*>(std::malloc(n));
  ASSERT_NE(p, nullptr);
  std::memset(p, 1, n);
  EXPECT_EQ(mallinfo2().hblkhd, mapped_before) << "the block was mmapped";
  std::free(p);
  EXPECT_GE(mallinfo2().fordblks, n) << "the freed block was given back to the system";
}
#else
TEST(Allocator, ReportsUnsupportedLibrary) { EXPECT_FALSE(keep_freed_memory()); }
#endif

}  // namespace
}  // namespace skelformer
