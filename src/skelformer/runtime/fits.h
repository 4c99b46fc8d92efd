// The fits after the network (`skelformer solve`, steps 3-5) without LibTorch: the plain-Eigen counterparts of
// fit/sequence_fit.h (root fit, sequence shape fit) and fit/pose_refine.h (pose refinement with the adaptive
// prior), on a KeypointBody. Same algorithms, constants and options (see those headers and docs/ik.md,
// "Inference"); the results agree with them to float rounding. Each frame is computed on its own (OpenMP over
// frames, one workspace per thread) and the shape fit's normal equations are summed over frames in a fixed
// order, so the results do not depend on the thread count.
//
// Arrays are row-major float32, metres and radians:
//   rotations [F, J, 3, 3] local (parent_from_joint; joint 0 world_from_root)
//   keypoints [F, K, 3] in the body's layout (any finite value where the weight is 0)
//   weight    [F, K] >= 0 (confidence; 0 = missing)
//   betas     [S'] with S' <= the body's S (zero-padded)
#pragma once

#include <Eigen/Dense>

#include <cstdint>
#include <vector>

#include "skelformer/runtime/fit_options.h"
#include "skelformer/runtime/keypoint_body.h"
#include "skelformer/runtime/rotation3.h"

namespace skelformer::runtime {

/// The robust down-weighting shared by the fits: w * min(1, inlier_m / max(residual, 1e-9)).
double robust_weight(double w, double residual, double inlier_m);

/// One frame's translation t minimising sum_k w_k |kp_k + t - y_k|^2, with `reweightings` passes of
/// robust_weight: kp [K], y [K, 3], w [K] >= 0 (no weight: t = 0).
Vec3 robust_translation(int64_t K, const Vec3* kp, const float* y, const float* w, int reweightings,
                        double inlier_m);


struct RootFit {
  std::vector<float> root;   // [F, 3, 3] the refined root (joint 0) rotation
  std::vector<float> trans;  // [F, 3] metres
};

/// Per frame, the rotation Q about the root joint and the translation t that move the posed keypoints (trans 0)
/// onto the input in the weighted least-squares sense (weighted Kabsch): root' = Q R_0.
RootFit fit_root(const KeypointBody& body, int64_t F, const float* rotations, const std::vector<float>& betas,
                 const float* keypoints, const float* weight, const RootFitOptions& options);


/// One shape for the sequence: minimises over b and a free translation t_f per frame
///   sum_f,k w_fk |kp_k(R_f, b) + t_f - y_fk|^2 + prior |b - b_init|^2
/// -> b [S'] (S' = betas_init.size()). With no weighted keypoint, b = b_init.
std::vector<float> fit_sequence_betas(const KeypointBody& body, int64_t F, const float* rotations,
                                      const float* keypoints, const float* weight,
                                      const std::vector<float>& betas_init, const ShapeFitOptions& options);


struct PoseRefine {
  std::vector<float> rotations;  // [F, J, 3, 3] local
  std::vector<float> trans;      // [F, 3] metres
  std::vector<float> keypoints;  // [F, K, 3] the answer's keypoints (refined rotations, the shape, trans)
  double noise_m = -1;           // estimated keypoint noise (per-axis sigma, m); -1 without adaptive_prior
  double prior = 0;              // the prior used
};

/// Per frame, a few Levenberg-Marquardt steps on the local rotations of joints [0, options.joints) and the
/// translation, minimising sum_k w_k |kp_k(R, b) + t - y_k|^2 + prior * sum_j |log(R_j R_ref,j^T)|^2 with
/// R_ref = `rotations` (the start), w = weight down-weighted beyond inlier_m.
PoseRefine refine_pose(const KeypointBody& body, int64_t F, const float* rotations, const std::vector<float>& betas,
                       const float* keypoints, const float* weight, const PoseRefineOptions& options);
/// The same answer with `rotations` [F, J, 3, 3] refined in place (the result's `rotations` is empty): no second
/// copy of a long sequence's rotations (docs/memory.md).
PoseRefine refine_pose_in_place(const KeypointBody& body, int64_t F, float* rotations,
                                const std::vector<float>& betas, const float* keypoints, const float* weight,
                                const PoseRefineOptions& options);

}  // namespace skelformer::runtime
