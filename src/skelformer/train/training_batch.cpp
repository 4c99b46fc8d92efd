#include "skelformer/train/training_batch.h"

#include <torch/torch.h>

#include <cmath>

#include "skelformer/core/check.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/keypoints/layout.h"
#include "skelformer/train/pose_statistics.h"

namespace skelformer {
namespace {

void corrupt(TrainingBatch& b, const at::Tensor& occlusion_rate, const at::Tensor& sigma, double outlier_prob,
             double outlier_max) {
  const int64_t B = b.keypoints.size(0), K = b.keypoints.size(1);
  auto opts = b.keypoints.options();
  b.visible = torch::rand({B, K}, opts) >= occlusion_rate.view({B, 1});
  auto x = b.keypoints + torch::randn({B, K, 3}, opts) * sigma.view({B, 1, 1});
  if (outlier_prob > 0) {
    auto is_out = (torch::rand({B, K, 1}, opts) < outlier_prob).to(opts.dtype());
    auto dir = torch::randn({B, K, 3}, opts);
    dir = dir / dir.norm(2, -1, true).clamp_min(1e-9);
    auto len = 0.05 + (outlier_max - 0.05) * torch::rand({B, K, 1}, opts);
    x = x + is_out * dir * len;
  }
  b.input = x;
}

// Hides one part per sample with probability p: the event (a row of `masks`, see part_drop_masks) is both hands,
// one hand, both feet or one side with equal odds, the side of a one-sided event fair.
void drop_parts(TrainingBatch& b, const at::Tensor& masks, double p) {
  if (p <= 0) return;
  SF_THROW_IF(!masks.defined() || masks.dim() != 2 || masks.size(0) != 6 || masks.size(1) != b.visible.size(1),
              "training batch: part_drop needs [6, K={}] part masks", b.visible.size(1));
  const int64_t B = b.visible.size(0);
  auto odds = torch::tensor({0.25, 0.125, 0.125, 0.25, 0.125, 0.125}, torch::kDouble);
  auto event = torch::multinomial(odds, B, /*replacement=*/true).to(b.visible.device());
  auto hide = masks.to(b.visible.device()).index_select(0, event);  // [B, K]
  auto take = (torch::rand({B, 1}) < p).to(b.visible.device());
  b.visible = b.visible.logical_and(hide.logical_and(take).logical_not());
}

void fill_ground_truth(TrainingBatch& b, const BodySubset& subset) {
  torch::NoGradGuard ng;
  auto out = subset.forward(b.rotations, b.betas);
  b.joints = out.joints;
  b.keypoints = out.keypoints;
  b.vertices = out.vertices;
  b.global_rotations = out.global_rotations;
}

}  // namespace

void AugmentOptions::validate() const {
  SF_THROW_IF(occlusion_max < 0 || occlusion_max >= 1, "augment: occlusion_max must be in [0, 1)");
  SF_THROW_IF(noise_max_m < 0 || outlier_max_m < 0.05 || outlier_prob < 0 || outlier_prob > 1,
              "augment: noise_max_m >= 0, outlier_max_m >= 0.05 and outlier_prob in [0, 1] expected");
  SF_THROW_IF(tilt_max_deg < 0 || tilt_max_deg > 180, "augment: tilt_max_deg must be in [0, 180]");
  SF_THROW_IF(yaw_max_deg < 0 || yaw_max_deg > 180, "augment: yaw_max_deg must be in [0, 180]");
  SF_THROW_IF(shape_std < 0, "augment: shape_std must be >= 0");
  SF_THROW_IF(synthetic_fraction < 0 || synthetic_fraction > 1, "augment: synthetic_fraction must be in [0, 1]");
  SF_THROW_IF(!(limb_mix >= 0 && limb_mix <= 1), "augment: limb_mix must be in [0, 1], got {}", limb_mix);
  SF_THROW_IF(!(part_drop >= 0 && part_drop <= 1), "augment: part_drop must be in [0, 1], got {}", part_drop);
}

at::Tensor random_body_rotations(int64_t n, double yaw_max_deg, double tilt_max_deg) {
  auto yaw = (torch::rand({n}) * 2 - 1) * (yaw_max_deg * M_PI / 180.0);
  auto aa_yaw = torch::zeros({n, 3});
  aa_yaw.select(1, 1).copy_(yaw);
  // Tilt: about a random horizontal axis, angle uniform in [0, max].
  auto phi = torch::rand({n}) * 2 * M_PI;
  auto tilt = torch::rand({n}) * (tilt_max_deg * M_PI / 180.0);
  auto aa_tilt = torch::stack({torch::cos(phi) * tilt, torch::zeros({n}), torch::sin(phi) * tilt}, 1);
  return torch::matmul(axis_angle_to_matrix(aa_tilt), axis_angle_to_matrix(aa_yaw));
}

void mix_limbs(at::Tensor& R, const at::Tensor& data, double p) {
  if (p <= 0) return;
  // SMPL+H body joints of each limb (collar, shoulder, elbow, wrist; hip, knee, ankle, foot).
  static const std::vector<std::vector<int64_t>> kLimbs = {{13, 16, 18, 20}, {14, 17, 19, 21}, {1, 4, 7, 10},
                                                          {2, 5, 8, 11}};
  const int64_t n = R.size(0);
  for (const auto& limb : kLimbs) {
    auto j = torch::tensor(limb, torch::kLong);
    auto take = (torch::rand({n}) < p).view({n, 1, 1, 1});
    auto donor = data.index_select(0, torch::randint(data.size(0), {n}, torch::kLong)).index_select(1, j);
    R.index_copy_(1, j, torch::where(take, donor, R.index_select(1, j)));
  }
}

at::Tensor part_drop_masks(const std::vector<std::string>& names) {
  const int64_t K = static_cast<int64_t>(names.size());
  auto masks = torch::zeros({6, K}, torch::kBool);
  const char* events[] = {"hands", "left_hand", "right_hand", "feet", "left_side", "right_side"};
  for (int64_t e = 0; e < 6; ++e)
    for (int k : body_part_keypoints(names, events[e])) masks[e][k] = true;
  return masks;
}

TrainingBatch make_training_batch(const PoseData& pose_data, int64_t batch, const BodySubset& subset,
                                  const at::Tensor& rest_joints, int64_t num_betas, const AugmentOptions& aug,
                                  at::Device device, const at::Tensor& part_masks) {
  const auto& data = pose_data.train;
  const auto& has_hands = pose_data.train_has_hands;
  const int64_t n_syn = data.defined() && data.size(0) > 0
                            ? static_cast<int64_t>(std::llround(batch * aug.synthetic_fraction))
                            : batch;
  const int64_t n_data = batch - n_syn;
  std::vector<at::Tensor> parts;
  if (n_data > 0) {
    auto idx = draw_training_frames(pose_data, n_data);
    auto R = data.index_select(0, idx).clone();
    mix_limbs(R, data, aug.limb_mix);
    auto no_hands = has_hands.index_select(0, idx).logical_not().view({n_data, 1, 1, 1});
    auto hands = random_hand_poses(n_data, rest_joints);
    R.slice(1, 22, 52).copy_(torch::where(no_hands, hands, R.slice(1, 22, 52)));
    parts.push_back(R);
  }
  if (n_syn > 0) {
    auto R = random_body_poses(n_syn, rest_joints);
    // Synthetic roots: a plausible posture in the data's frame is upright; the body rotation below adds the rest.
    parts.push_back(R);
  }
  auto R = torch::cat(parts);
  auto body_rot = random_body_rotations(batch, aug.yaw_max_deg, aug.tilt_max_deg);
  R.select(1, 0).copy_(torch::matmul(body_rot, R.select(1, 0)));
  TrainingBatch b;
  b.rotations = R.to(device);
  b.betas = (torch::randn({batch, num_betas}) * aug.shape_std).to(device);
  fill_ground_truth(b, subset);
  auto occ = (torch::rand({batch}) * aug.occlusion_max).to(device);
  auto sigma = (torch::rand({batch}) * aug.noise_max_m).to(device);
  corrupt(b, occ, sigma, aug.outlier_prob, aug.outlier_max_m);
  drop_parts(b, part_masks, aug.part_drop);
  return b;
}

TrainingBatch make_eval_batch(const at::Tensor& rotations, const at::Tensor& betas, const BodySubset& subset,
                              double occlusion, double noise_m, const at::Tensor& hidden) {
  TrainingBatch b;
  b.rotations = rotations;
  b.betas = betas;
  fill_ground_truth(b, subset);
  const int64_t B = rotations.size(0);
  auto o = rotations.options();
  corrupt(b, torch::full({B}, occlusion, o), torch::full({B}, noise_m, o), 0.0, 0.3);
  if (hidden.defined()) b.visible = b.visible.logical_and(hidden.to(b.visible.device()).logical_not().unsqueeze(0));
  return b;
}

}  // namespace skelformer
