// The options of the fits after the network (root fit, sequence shape fit, pose refinement; docs/ik.md,
// "Inference"), shared by the LibTorch fits (fit/sequence_fit.h, fit/pose_refine.h) and the LibTorch-free ones
// (runtime/fits.h), so both take the same settings with the same defaults and checks (fit_options.cpp).
#pragma once

#include <cstdint>

namespace skelformer {

struct RootFitOptions {
  bool rotate = true;         // false: translation only
  int reweightings = 2;       // robust passes: keypoints farther than inlier_m from the fit are down-weighted
  double inlier_m = 0.05;
  int64_t min_keypoints = 6;  // frames with fewer weighted keypoints keep their root rotation
  int64_t batch = 1024;       // frames per body forward (the LibTorch fit; the runtime poses frame by frame)
  void validate() const;
};

struct ShapeFitOptions {
  double prior = 3e-3;       // weight of |b - b_init|^2 (m^2 per unit confidence); > 0
  int64_t max_frames = 256;  // frames used (evenly spaced over the sequence)
  int reweightings = 2;      // robust passes
  double inlier_m = 0.05;
  void validate() const;
};

struct PoseRefineOptions {
  int iterations = 2;             // Levenberg-Marquardt steps
  double prior = 0.05;            // weight of the squared rotation change (m^2 per rad^2 per unit confidence)
  // adaptive_prior: prior = (max(sigma, noise_floor_m) / rotation_sigma)^2 with sigma the keypoint noise
  // estimated by a probe fit with probe_prior on up to probe_frames frames; `prior` is then unused.
  bool adaptive_prior = true;
  double rotation_sigma = 0.075;  // rad
  double noise_floor_m = 0.005;
  double probe_prior = 0.01;
  int64_t probe_frames = 256;
  int64_t joints = 22;            // refine joints [0, joints): 22 = the body, 52 = with fingers
  double inlier_m = 0.05;
  double damping = 1e-3;          // H + damping * (block means of diag H) at the start; per frame x0.3 / x10
  int64_t min_keypoints = 6;      // frames with fewer weighted keypoints keep their rotations
  int64_t batch = 128;            // frames per step (the LibTorch fit: 512 was 1.5x slower); unused by the runtime
  void validate(int64_t num_joints) const;
};

}  // namespace skelformer

namespace skelformer::runtime {
using skelformer::PoseRefineOptions;
using skelformer::RootFitOptions;
using skelformer::ShapeFitOptions;
}  // namespace skelformer::runtime
