// libFuzzer entry point: the one target linked beside this file (fuzz/CMakeLists.txt, -DSKELFORMER_FUZZ=ON).
#include <cstdio>
#include <cstdlib>

#include "fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const skelformer::fuzz::FuzzFn fn = [] {
    auto& r = skelformer::fuzz::registry();
    if (r.size() != 1) {
      std::fprintf(stderr, "fuzz: %zu targets linked into one libFuzzer executable, expected 1\n", r.size());
      std::abort();
    }
    return r.begin()->second;
  }();
  fn({data, size});
  return 0;
}
