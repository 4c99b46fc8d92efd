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

namespace skelformer {

struct PoseRefineOptions {
  int iterations = 2;          // Levenberg-Marquardt steps (from the network's answer, 1-2 converge)
  double prior = 0.05;         // weight of the squared rotation change (m^2 per rad^2 per unit confidence); > 0
  // adaptive_prior: the prior follows the keypoints' noise, estimated from a probe fit with probe_prior on up to
  // probe_frames frames: prior = (max(sigma, noise_floor_m) / rotation_sigma)^2 (MAP weighting with Gaussian
  // keypoint noise sigma per axis and Gaussian rotation errors rotation_sigma per axis around the network's
  // answer); `prior` is then unused.
  bool adaptive_prior = true;
  double rotation_sigma = 0.075;  // rad
  double noise_floor_m = 0.005;
  double probe_prior = 0.01;
  int64_t probe_frames = 256;
  int64_t joints = 22;         // refine joints [0, joints): 22 = the body (root to wrists), 52 = with fingers
  double inlier_m = 0.05;      // residuals beyond this are down-weighted (w * inlier_m / r)
  double damping = 1e-3;       // Levenberg-Marquardt: H + damping diag(H) at the start, per frame x0.3 / x10
  int64_t min_keypoints = 6;   // frames with fewer weighted keypoints keep their rotations
  int64_t batch = 128;         // frames per step (512 was 1.5x slower: its temporaries left the cache)
  void validate(int64_t num_joints) const;
};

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
