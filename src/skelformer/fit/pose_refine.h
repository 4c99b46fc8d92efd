// Keypoint-consistent pose refinement after the network (`skelformer solve`, step 5): a few batched
// Levenberg-Marquardt steps per frame on the body joints' local rotations and the translation, so that the posed
// keypoints move onto the input where the keypoints observe the pose, while a prior holds every rotation near
// the network's answer where they do not (spine splits, limb twist with a straight limb, pelvis tilt).
//
// Per frame, with the shape fixed, it minimises
//   sum_k w_k |kp_k(R, b) + t - y_k|^2 + prior * sum_j |log(R_j R_ref,j^T)|^2
// over the refined joints' local rotations R_j and t (metres and radians; w = confidence, down-weighted beyond
// inlier_m as in the other fits). The Jacobian is exact for the skinning (without pose blend shapes): a
// rotation w about joint j's posed position c_j moves every keypoint part carried by j and its descendants by
// w x (x - c_j). Each step is one (3n + 3)-square linear solve per frame (n refined joints), and a step that
// raises a frame's energy is refused (its damping grows).
#pragma once

#include <ATen/Tensor.h>

#include <cstdint>

#include "skelformer/fit/body_subset.h"
#include "skelformer/runtime/fit_options.h"  // PoseRefineOptions

namespace skelformer {

struct PoseRefine {
  at::Tensor rotations;  // [F, J, 3, 3] local
  at::Tensor trans;      // [F, 3] metres
  at::Tensor keypoints;  // [F, K, 3] metres: the answer's keypoints (refined rotations, betas, trans)
  double noise_m = -1;   // estimated keypoint noise (per-axis sigma, m); -1 without adaptive_prior
  double prior = 0;      // the prior used
};

/// rotations [F, J, 3, 3] local (the start and the prior's reference), betas [S], keypoints [F, K, 3] metres
/// in the subset's layout (any finite value where weight = 0), weight [F, K] >= 0 -> refined rotations, the
/// translation that fits them and the keypoints they give (CPU float). The shape's Jacobian parts are computed once for the sequence.
PoseRefine refine_pose(const BodySubset& subset, const at::Tensor& rotations, const at::Tensor& betas,
                       const at::Tensor& keypoints, const at::Tensor& weight, const PoseRefineOptions& options);

}  // namespace skelformer
