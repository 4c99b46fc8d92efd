// .npz file (zip of .npy members, stored or deflated) -> Npz (core/npy.h read_npz).
#include "fuzz_target.h"
#include "skelformer/core/npy.h"

SF_FUZZ_TARGET(npz) {
  const std::string path = skelformer::fuzz::write_file(skelformer::fuzz::fresh_dir(), "input.npz", in.text());
  skelformer::fuzz::expect_clean(path, [&] {
    for (const auto& [key, a] : skelformer::read_npz(path)) (void)a.numel();
  });
}
