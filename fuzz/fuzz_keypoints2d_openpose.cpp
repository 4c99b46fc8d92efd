// OpenPose JSON folder, one file per frame (io/keypoints2d_io.h read_keypoints2d on a camera folder). The input
// holds up to 8 frame files separated by lines "#frame"; an optional first line "#sf layout=<name>" gives the
// layout (default body25b).
#include "fuzz_target.h"
#include "skelformer/io/keypoints2d_io.h"

#include <fmt/format.h>

SF_FUZZ_TARGET(keypoints2d_openpose) {
  std::string_view text = in.text();
  auto options = skelformer::fuzz::take_options(text);
  const std::string dir = skelformer::fuzz::fresh_dir();
  auto parts = skelformer::fuzz::split_parts(text, "\n#frame\n", 8);
  for (size_t i = 0; i < parts.size(); ++i)
    skelformer::fuzz::write_file(dir, fmt::format("cam1_json/cam1_{:012d}_keypoints.json", i), parts[i]);
  skelformer::Keypoints2DReadOptions ro;
  ro.layout = options.count("layout") ? options["layout"] : "body25b";
  if (!skelformer::fuzz::known_layout(ro.layout)) return;
  const std::string folder = dir + "/cam1_json";
  skelformer::fuzz::expect_clean(folder, [&] { (void)skelformer::read_keypoints2d({folder}, ro); });
}
