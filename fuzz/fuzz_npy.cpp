// .npy bytes -> NpyArray (core/npy.h parse_npy), then every element converted as a reader would.
#include "fuzz_target.h"
#include "skelformer/core/npy.h"

SF_FUZZ_TARGET(npy) {
  const std::string what = "input.npy";
  skelformer::fuzz::expect_clean(what, [&] {
    skelformer::NpyArray a = skelformer::parse_npy(std::string(in.text()), what);
    if (a.is_numeric()) {
      (void)a.to_doubles();
      (void)a.to_ints();
    } else {
      (void)a.to_strings();
    }
  });
}
