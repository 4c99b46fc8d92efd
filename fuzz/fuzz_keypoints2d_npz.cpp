// 2D keypoints, the project's 2D npz (all cameras in one file) (io/keypoints2d_io.h read_keypoints2d). An optional first
// line "#sf layout=<name> width=<px> height=<px>" gives what the command line would (default coco17, no size).
#include "fuzz_target.h"
#include "skelformer/io/keypoints2d_io.h"

#include <cstdlib>

SF_FUZZ_TARGET(keypoints2d_npz) {
  std::string_view text = in.text();
  auto options = skelformer::fuzz::take_options(text);
  const std::string path = skelformer::fuzz::write_file(skelformer::fuzz::fresh_dir(), "keypoints.npz", text);
  skelformer::Keypoints2DReadOptions ro;
  ro.layout = options.count("layout") ? options["layout"] : "coco17";
  if (!skelformer::fuzz::known_layout(ro.layout)) return;
  ro.image_width = options.count("width") ? std::atoi(options["width"].c_str()) : 0;
  ro.image_height = options.count("height") ? std::atoi(options["height"].c_str()) : 0;
  skelformer::fuzz::expect_clean(path, [&] { (void)skelformer::read_keypoints2d({path}, ro); });
}
