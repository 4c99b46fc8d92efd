// 2D keypoints, the project's 2D npz (all cameras in one file) (io/keypoints2d_io.h read_keypoints2d). An optional first
// line "#sf layout=<name> width=<px> height=<px>" gives what the command line would (default coco17, no size).
#include "fuzz_target.h"

SF_FUZZ_TARGET(keypoints2d_npz) { skelformer::fuzz::read_keypoints2d_file(in, "keypoints.npz"); }
