// BVH motion (io/bvh_io.h read_bvh), then forward kinematics of its first frames, as bvh2amass would run it.
#include <algorithm>

#include "fuzz_target.h"
#include "skelformer/io/bvh_io.h"

SF_FUZZ_TARGET(bvh) {
  const std::string path = skelformer::fuzz::write_file(skelformer::fuzz::fresh_dir(), "motion.bvh", in.text());
  skelformer::fuzz::expect_clean(path, [&] {
    skelformer::BvhMotion m = skelformer::read_bvh(path);
    (void)skelformer::bvh_forward(m, 0, std::min<int64_t>(m.num_frames, 4));
  });
}
