// The optimisation fit (`skelformer solve --solver optim | optim-temporal | transformer+refine`): an
// SMPLify-style fit of the body's pose, shape and translation to 3D keypoints with confidences, by L-BFGS
// (LibTorch, strong Wolfe line search) through the body's keypoint skinning.
//
// Per frame, with x the body joints' axis-angles (joints 1-21), R_0 the root, h the finger axis-angles, t the
// translation and b the sequence's shape, it minimises (units: negative log-likelihood)
//   sum_k w_k rho(|kp_k(x, R_0, h, b) + t - y_k|^2) / (2 sigma^2)           keypoints (Geman-McClure rho)
//   + lambda_s (gmm.nll(x) + bend(x)) + limit_weight * gmm.limit_penalty(x)  learned pose prior, joint limits
//   + |h - h_0|^2 / (2 sigma_h^2)                                            fingers near their start
//   [+ |x - x_0|^2 / (2 sigma_a^2)]                                          anchor (transformer+refine)
//   [+ sum_t rho_a(|J_t+1 - 2 J_t + J_t-1|^2) / (2 (a dt^2)^2)]              temporal: body joints' acceleration
//                                   (Geman-McClure at 3 a dt^2: a jump or a fast move costs a bounded amount)
// where bend(x) is SMPLify's term against elbows and knees bending backwards, and lambda_s falls over the
// stages (a strong prior first, so that the fit does not leave the space of poses while it is far off).
// Between stages the shape is refitted in closed form (fit_sequence_betas, sequence_fit.h) with the prior
// shape_prior |b - b_0|^2 (b_0 = the start: zero for optim), so shape and pose alternate; the root rotation and
// translation are fitted with the pose from the first stage on (the caller starts them from fit_root).
//
// Frames are solved in batches of `batch` (one L-BFGS problem each: the frames' energies summed). With
// `temporal` the last stage adds the acceleration term (the earlier ones fit each frame alone, as a VPoser-t
// style fit starts from per-frame fits); its batches are consecutive chunks linked by the previous chunk's last
// two frames.
#pragma once

#include <ATen/Tensor.h>

#include <cstdint>
#include <vector>

#include "skelformer/fit/body_subset.h"
#include "skelformer/fit/pose_gmm.h"

namespace skelformer {

struct OptimFitOptions {
  std::vector<double> stages = {10.0, 3.0, 1.0};  // lambda_s per stage (1 = the prior at its MAP weight; >= 0)
  int iterations = 100;         // L-BFGS iterations per stage and batch (30 stops far from the minimum)
  double sigma_m = 0.02;        // keypoint noise per axis (m) of the data term; > 0
  double robust_m = 0.3;        // Geman-McClure scale (m): residuals beyond it count less (not too small: a
                                // keypoint far from a poor start must still pull)
  double limit_weight = 100.0;  // per rad^2 outside the prior's limits
  double bend_weight = 1.0;     // SMPLify's elbow/knee term (scaled by lambda_s)
  double hand_sigma_rad = 0.3;  // fingers: Gaussian around their start per axis-angle value
  double anchor_sigma_rad = 0;  // > 0: the body joints held near their start (transformer+refine)
  bool temporal = false;        // add the acceleration term in the last stage (VPoser-t style)
  double accel_sigma = 10.0;    // m/s^2: sigma of the body joints' acceleration (temporal)
  double fps = 30.0;            // frame rate of the sequence (temporal)
  double shape_prior = 3e-3;    // weight of |b - b_0|^2 in the shape refits (m^2 per unit confidence; as solve's)
  bool fit_shape = true;        // refit the shape between stages
  int64_t batch = 64;           // frames per L-BFGS problem (temporal: chunk length)
  void validate() const;
};

struct OptimFit {
  at::Tensor rotations;  // [F, J, 3, 3] local
  at::Tensor trans;      // [F, 3] metres
  at::Tensor betas;      // [S]
  at::Tensor keypoints;  // [F, K, 3] the answer's keypoints (metres)
  double energy_start = 0, energy_end = 0;  // the last stage's energy per frame, before and after
};

/// rotations [F, J, 3, 3] local, betas [S], trans [F, 3] (the start), keypoints [F, K, 3] metres in the subset's
/// layout (any finite value where weight = 0), weight [F, K] >= 0 -> the fit (CPU float). Shows progress.
OptimFit fit_body_optim(const BodySubset& subset, const PoseGmm& prior, const at::Tensor& rotations,
                        const at::Tensor& betas, const at::Tensor& trans, const at::Tensor& keypoints,
                        const at::Tensor& weight, const OptimFitOptions& options);

}  // namespace skelformer
