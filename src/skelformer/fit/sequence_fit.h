// Closed-form fits after the network (`skelformer solve`, steps 3 and 4): the sequence's shape and each frame's
// root motion, so that the posed keypoints sit on the input. Neither runs the network again nor iterates a
// nonlinear optimiser: the shape fit is one S x S linear solve per reweighting, the root fit one weighted
// Procrustes (Kabsch) per frame.
//
// Why they are exact: with the rotations fixed, the posed keypoints are affine in the betas (the rest joints
// J(b) and vertices v(b) are linear in b, and forward kinematics and skinning are linear in them), so least
// squares over b is linear. A rotation of the root about the root joint moves every posed point rigidly.
#pragma once

#include <ATen/Tensor.h>

#include <cstdint>

#include "skelformer/fit/body_subset.h"
#include "skelformer/runtime/fit_options.h"  // RootFitOptions, ShapeFitOptions

namespace skelformer {

/// The robust down-weighting shared by the fits after the network: w * min(1, inlier_m / r) for weights w and
/// residual distances r of the same shape [.., K].
at::Tensor robust_weights(const at::Tensor& w, const at::Tensor& residual, double inlier_m);

/// The translation t [n, 3] that minimises sum_k w_k |kp_k + t - y_k|^2, with `reweightings` passes of
/// robust_weights: kp, y [n, K, 3], w [n, K] >= 0 (frames with no weight get t = 0).
at::Tensor robust_translation(const at::Tensor& kp, const at::Tensor& y, const at::Tensor& w, int reweightings,
                              double inlier_m);

/// One shape for a sequence: minimises over b and a free translation t_f per frame
///   sum_f,k w_fk |kp_k(R_f, b) + t_f - y_fk|^2 + prior |b - b_init|^2
/// rotations [F, J, 3, 3] local, keypoints [F, K, 3] metres in the subset's layout (any finite value where
/// w = 0), weight [F, K] >= 0, b_init [S] -> b [S] (CPU float). With no weighted keypoint, b = b_init.
at::Tensor fit_sequence_betas(const BodySubset& subset, const at::Tensor& rotations, const at::Tensor& keypoints,
                              const at::Tensor& weight, const at::Tensor& betas_init, const ShapeFitOptions& options);

struct RootFit {
  at::Tensor root;   // [F, 3, 3] the refined root (joint 0) rotation
  at::Tensor trans;  // [F, 3] metres
};

/// Per frame, the rotation Q about the root joint and the translation t that move the posed keypoints (betas
/// [S], trans 0) onto the input in the weighted least-squares sense: root' = Q R_0. Same shapes as above.
RootFit fit_root(const BodySubset& subset, const at::Tensor& rotations, const at::Tensor& betas,
                 const at::Tensor& keypoints, const at::Tensor& weight, const RootFitOptions& options);

}  // namespace skelformer
