// Test support for the fits after the network (sequence_fit_test.cpp, pose_refine_test.cpp): the default body,
// its wholebody65 subset, and random posed sequences with their exact keypoints. Test-only (not in sf_ik).
#pragma once

#include <torch/torch.h>

#include "skelformer/body/body.h"
#include "skelformer/body/default_body.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/ik/body_subset.h"
#include "skelformer/ik/pose_prior.h"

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

struct Sequence {
  at::Tensor rotations, betas, trans, keypoints;
};

/// F frames of random poses (root turned up to ~0.5 rad), one random shape, a translation per frame.
inline Sequence sequence(int64_t F, uint64_t seed) {
  torch::manual_seed(seed);
  Sequence s;
  s.rotations = random_body_poses(F, rest_joints(body(), torch::zeros({1, 16})).squeeze(0));
  s.rotations.select(1, 0).copy_(axis_angle_to_matrix(torch::randn({F, 3}) * 0.5));
  s.betas = torch::randn({16});
  s.trans = torch::randn({F, 3});
  s.keypoints = keypoints_of(s.rotations, s.betas, s.trans);
  return s;
}

}  // namespace skelformer::fit_test
