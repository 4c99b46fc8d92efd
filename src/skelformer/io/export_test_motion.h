// A short synthetic motion for the export tests (header-only, test use only): the demo poses (body/demo_poses.h)
// blended over the frames, a turning root, a walk along a path and a non-zero shape, in a Z-up world like a
// Pose2Sim calibration's (the body's +Y up is the world's +Z, its facing +Z the world's -Y), optionally tilted.
#pragma once

#include <torch/torch.h>

#include <cmath>

#include "skelformer/body/demo_poses.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/io/motion_io.h"

namespace skelformer::export_testing {

/// F frames at `fps`; `tilt` (radians) leans the whole world about its x axis on top of the Z-up change.
inline MotionSequence z_up_motion(int64_t F = 12, double fps = 30.0, double tilt = 0.0) {
  auto demo = demo_poses().to(torch::kDouble);  // [3, 156]: rest, walk, reach
  auto poses = torch::zeros({F, 156}, torch::kDouble);
  auto trans = torch::zeros({F, 3}, torch::kDouble);
  for (int64_t f = 0; f < F; ++f) {
    const double s = F > 1 ? double(f) / double(F - 1) : 0.0;  // 0 .. 1
    auto row = s < 0.5 ? demo[0] * (1 - 2 * s) + demo[1] * (2 * s) : demo[1] * (2 - 2 * s) + demo[2] * (2 * s - 1);
    poses[f].copy_(row);
    // Root: the body turns about its up axis (0.2 .. 1.4 rad) and leans a little, then the world change.
    auto body_root = torch::matmul(axis_angle_to_matrix(torch::tensor({0.0, 0.2 + 1.2 * s, 0.0}, torch::kDouble)),
                                   axis_angle_to_matrix(torch::tensor({0.15 * s, 0.0, -0.1 * s}, torch::kDouble)));
    auto world = axis_angle_to_matrix(torch::tensor({M_PI / 2 + tilt, 0.0, 0.0}, torch::kDouble));
    poses[f].slice(0, 0, 3).copy_(matrix_to_axis_angle(torch::matmul(world, torch::matmul(body_root,
        axis_angle_to_matrix(row.slice(0, 0, 3))))));
    auto path = torch::tensor({0.4 + 0.8 * s, 1.5 - 0.3 * s, 0.95 + 0.05 * std::sin(6.0 * s)}, torch::kDouble);
    trans[f].copy_(path);
  }
  MotionSequence m;
  m.poses = poses;
  m.trans = trans;
  m.betas = torch::tensor({1.2, -0.8, 0.5, 0.3, -0.4, 0.2, 0.0, 0.1, -0.2, 0.3, 0.0, 0.0, 0.1, -0.1, 0.0, 0.05},
                          torch::kDouble);
  m.fps = fps;
  return m;
}

}  // namespace skelformer::export_testing
