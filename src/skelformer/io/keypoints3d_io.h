// The 3D-keypoint npz of docs/architecture.md (what `skelformer triangulate` writes and `skelformer solve` reads):
//   keypoints  [F, K, 3] float32, metres, world frame; NaN where the keypoint is missing
//   confidence [F, K]    float32 in [0, 1]; 0 = missing (the keypoint is then NaN, never a zero point)
//   layout     0-d string, a registered layout name (skelformer/keypoints/layout.h) or a custom name
//   fps        0-d float64, frames per second
// Optional members, written when present (triangulation diagnostics):
//   reprojection_error [F, K] float32, mean pixel error over the views used (NaN where missing)
//   views_used         [F, K] int32, bit c set when camera c contributed
//   camera_names       [C] strings, the cameras the bits refer to
#pragma once

#include <string>
#include <vector>

#include "skelformer/keypoints/keypoints3d.h"

namespace skelformer {

void write_keypoints3d_npz(const std::string& path, const Keypoints3D& k);
/// Reads and validates; errors name the file and the member.
Keypoints3D read_keypoints3d_npz(const std::string& path);

/// CSV, one row per frame: frame, time, then per keypoint <name>_x, <name>_y, <name>_z (metres, world frame;
/// empty when missing), <name>_confidence. `names` are the keypoint names ([K]).
void write_keypoints3d_csv(const std::string& path, const Keypoints3D& k, const std::vector<std::string>& names);

}  // namespace skelformer
