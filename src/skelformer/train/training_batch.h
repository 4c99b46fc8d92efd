// Building one training (or validation) batch (paper Sec. 3.4-3.5): poses from the data and the synthetic source,
// limbs mixed between data frames (optional), natural hands where the data has none, a random body rotation, random shapes, ground-truth keypoints from the
// body's regressor after FK, then the input corruptions (occlusion, Gaussian noise, outliers, missing body parts).
#pragma once

#include <ATen/Tensor.h>

#include <string>
#include <vector>

#include "skelformer/fit/body_subset.h"
#include "skelformer/train/pose_data.h"

namespace skelformer {

struct AugmentOptions {
  double occlusion_max = 0.4;     // per-sample occlusion rate ~ U(0, max); each keypoint hidden with that rate
  double noise_max_m = 0.03;      // per-sample Gaussian noise sigma ~ U(0, max) (metres)
  double outlier_prob = 0.01;     // per-keypoint probability of an outlier
  double outlier_max_m = 0.3;     // outlier displacement: uniform direction, length ~ U(0.05, max)
  double yaw_max_deg = 180.0;     // body rotation: yaw about +y uniform in [-max, max] ...
  double tilt_max_deg = 30.0;     // ... then a tilt of up to this angle
  double shape_std = 1.0;         // betas ~ N(0, shape_std^2) (shape augmentation)
  double synthetic_fraction = 0.2;  // share of the batch from random_body_poses
  // Limb mixing: for each data sample and each limb (either arm from the collar to the wrist, either leg from the
  // hip to the toes), with this probability the limb's local rotations come from another random data frame.
  // New combinations of real limb postures; the data has 25 k frames, which the network starts to memorise.
  double limb_mix = 0.0;
  // Part-level dropout: per sample, with this probability one body part's keypoints are all missing: both hands
  // (1/4 of the events), one hand (1/4), both feet (1/4) or one whole side (1/4), so that input without hands
  // (BODY_25-type files) or a view that loses a limb still gives a sensible body.
  double part_drop = 0.0;
  void validate() const;
};

struct TrainingBatch {
  at::Tensor rotations;        // [B, J, 3, 3] ground-truth local rotations (after the body rotation)
  at::Tensor betas;            // [B, S]
  at::Tensor global_rotations; // [B, J, 3, 3]
  at::Tensor joints;           // [B, J, 3]
  at::Tensor keypoints;        // [B, K, 3] clean ground-truth keypoints
  at::Tensor vertices;         // [B, n, 3] loss vertices
  at::Tensor input;            // [B, K, 3] corrupted keypoints (the network input)
  at::Tensor visible;          // [B, K] bool
};

/// A random yaw about +y (uniform in [-yaw_max_deg, yaw_max_deg]) composed with a random tilt of up to
/// `tilt_max_deg`: [n, 3, 3].
at::Tensor random_body_rotations(int64_t n, double yaw_max_deg, double tilt_max_deg);

/// Limb mixing (AugmentOptions::limb_mix) in place: R [n, J, 3, 3] local rotations, data [N, J, 3, 3]; each of
/// the four limbs of each sample is replaced, with probability p, by that limb of a random data frame.
void mix_limbs(at::Tensor& R, const at::Tensor& data, double p);

/// [6, K] bool: the keypoints (of a layout with these names) that each part-drop event hides, in the order both
/// hands, left hand, right hand, both feet, left side, right side (keypoints/layout.h's body_part_keypoints).
at::Tensor part_drop_masks(const std::vector<std::string>& keypoint_names);

/// Draws a training batch: poses from `data` (draw_training_frames: by source weight), `rest_joints` [J, 3] of the
/// body for the synthetic hands, `part_masks` from part_drop_masks (may be undefined when aug.part_drop is 0).
/// Uses the global generator. All outputs float32 on `subset`'s device.
TrainingBatch make_training_batch(const PoseData& data, int64_t batch, const BodySubset& subset,
                                  const at::Tensor& rest_joints, int64_t num_betas, const AugmentOptions& aug,
                                  at::Device device, const at::Tensor& part_masks = {});

/// Ground truth + corruption for given poses (no sampling, no body rotation, no synthetic mixing): rotations
/// [B, J, 3, 3], betas [B, S]; fixed occlusion rate and noise sigma (the paper's protocol: 0.2, 0.02 m);
/// `hidden` [K] bool (optional): keypoints missing in every sample (e.g. the hands of a BODY_25-type input).
TrainingBatch make_eval_batch(const at::Tensor& rotations, const at::Tensor& betas, const BodySubset& subset,
                              double occlusion, double noise_m, const at::Tensor& hidden = {});

}  // namespace skelformer
