// Test support for the fits after the network (sequence_fit_test.cpp, pose_refine_test.cpp): the default body,
// its wholebody65 subset, and random posed sequences with their exact keypoints. Test-only (not in sf_ik).
#pragma once

#include <torch/torch.h>

#include "skelformer/body/body.h"
#include "skelformer/body/default_body.h"
#include "skelformer/body/demo_poses.h"
#include "skelformer/fit/body_subset.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer::fit_test {

inline const BodyModel& body() {
  static const BodyModel b = make_default_body();
  return b;
}

inline const BodySubset& subset() {
  static const BodySubset s(body(), "wholebody65", 1);
  return s;
}

/// R [F, 52, 3, 3], betas [16], trans [F, 3] -> the wholebody65 keypoints [F, 65, 3] of the default body.
inline at::Tensor keypoints_of(const at::Tensor& R, const at::Tensor& betas, const at::Tensor& trans) {
  auto out = forward(body(), R, betas.expand({R.size(0), 16}), trans);
  return regress_keypoints(body(), "wholebody65", out.vertices);
}

/// n random poses [n, 52, 3, 3] with bent limbs: each joint takes the rotation of the "walk" or the "reach" demo
/// pose (body/demo_poses.h) at random, turned by a random rotation of about 0.25 rad; the root is the identity.
inline at::Tensor random_poses(int64_t n) {
  auto demo = axis_angle_to_matrix(demo_poses().slice(0, 1, 3).view({2, 52, 3}));  // walk, reach
  auto pick = torch::randint(0, 2, {n, 52}, torch::kLong);
  auto base = demo.index({pick, torch::arange(52).unsqueeze(0).expand({n, 52})});  // [n, 52, 3, 3]
  auto R = torch::matmul(axis_angle_to_matrix(torch::randn({n, 52, 3}) * 0.15), base);
  R.select(1, 0).copy_(torch::eye(3).expand({n, 3, 3}));
  return R;
}

struct Sequence {
  at::Tensor rotations, betas, trans, keypoints;
};

/// F frames of random poses (root turned up to ~0.5 rad), one random shape, a translation per frame.
inline Sequence sequence(int64_t F, uint64_t seed) {
  torch::manual_seed(seed);
  Sequence s;
  s.rotations = random_poses(F);
  s.rotations.select(1, 0).copy_(axis_angle_to_matrix(torch::randn({F, 3}) * 0.5));
  s.betas = torch::randn({16});
  s.trans = torch::randn({F, 3});
  s.keypoints = keypoints_of(s.rotations, s.betas, s.trans);
  return s;
}

}  // namespace skelformer::fit_test
