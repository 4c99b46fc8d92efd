// The project's 3D keypoint npz (io/keypoints3d_io.h read_keypoints3d_npz).
#include "fuzz_target.h"
#include "skelformer/io/keypoints3d_io.h"

SF_FUZZ_TARGET(keypoints3d_npz) {
  const std::string path = skelformer::fuzz::write_file(skelformer::fuzz::fresh_dir(), "keypoints3d.npz", in.text());
  skelformer::fuzz::expect_clean(path, [&] { (void)skelformer::read_keypoints3d_npz(path); });
}
