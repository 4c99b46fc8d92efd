// Tests of the training batch: limb mixing between data frames, sampling by source weight, part-level dropout.
#include "skelformer/train/training_batch.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <set>

#include "skelformer/core/check.h"
#include "skelformer/fit/fit_test_support.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/keypoints/layout.h"
#include "skelformer/train/pose_statistics.h"

namespace skelformer {
namespace {

// N frames; frame i has every joint turned by 0.01 (i + 1) rad about x, so a rotation names its frame.
at::Tensor labelled_frames(int64_t N) {
  auto angle = (torch::arange(N, torch::kFloat) + 1) * 0.01;
  auto aa = torch::zeros({N, 52, 3});
  aa.select(2, 0).copy_(angle.view({N, 1}).expand({N, 52}));
  return axis_angle_to_matrix(aa);
}

// The frame a rotation came from: [..., 3, 3] -> [...] long.
at::Tensor frame_of(const at::Tensor& R) {
  return (torch::atan2(R.select(-2, 2).select(-1, 1), R.select(-2, 1).select(-1, 1)) / 0.01 - 1).round().to(torch::kLong);
}

TEST(LimbMix, ReplacesWholeLimbsFromOtherFramesAndNothingElse) {
  torch::manual_seed(1);
  const int64_t N = 50, n = 400;
  auto data = labelled_frames(N);
  auto R = data.index_select(0, torch::zeros({n}, torch::kLong)).clone();  // every sample is frame 0
  auto before = R.clone();
  mix_limbs(R, data, 0.0);
  EXPECT_TRUE(torch::equal(R, before));
  mix_limbs(R, data, 0.5);
  auto f = frame_of(R);  // [n, 52]
  const std::vector<std::vector<int64_t>> limbs = {{13, 16, 18, 20}, {14, 17, 19, 21}, {1, 4, 7, 10}, {2, 5, 8, 11}};
  std::set<int64_t> limb_joints;
  int64_t replaced = 0;
  for (const auto& limb : limbs) {
    for (int64_t j : limb) {
      limb_joints.insert(j);
      EXPECT_TRUE(torch::equal(f.select(1, j), f.select(1, limb[0]))) << "joint " << j << " left its limb";
    }
    replaced += (f.select(1, limb[0]) != 0).sum().item<int64_t>();
  }
  for (int64_t j = 0; j < 52; ++j)
    if (!limb_joints.count(j)) EXPECT_TRUE(torch::equal(f.select(1, j), torch::zeros({n}, torch::kLong))) << j;
  // About half of the 4 n limbs, less the donors that happen to be frame 0 (1 in 50).
  EXPECT_NEAR(static_cast<double>(replaced) / (4 * n), 0.5 * 49.0 / 50.0, 0.05);
  // The four limbs draw their donors independently.
  EXPECT_FALSE(torch::equal(f.select(1, 13), f.select(1, 14)));
}

TEST(LimbMix, OptionIsValidated) {
  AugmentOptions a;
  a.limb_mix = 1.5;
  EXPECT_THROW(a.validate(), Error);
  a.limb_mix = 0.3;
  EXPECT_NO_THROW(a.validate());
}

TEST(PoseSampling, DrawsEachSourceByItsWeightAndStaysInItsRange) {
  torch::manual_seed(3);
  PoseData d;
  d.train = torch::zeros({100, 52, 3, 3});
  d.sources.resize(2);
  d.sources[0].begin = 0, d.sources[0].end = 90, d.sources[0].weight = 0.2;
  d.sources[1].begin = 90, d.sources[1].end = 100, d.sources[1].weight = 0.8;
  auto idx = draw_training_frames(d, 20000);
  ASSERT_EQ(idx.size(0), 20000);
  EXPECT_GE(idx.min().item<int64_t>(), 0);
  EXPECT_LT(idx.max().item<int64_t>(), 100);
  EXPECT_NEAR((idx >= 90).to(torch::kDouble).mean().item<double>(), 0.8, 0.015);  // not 0.1, the frame share
  // Within a source the frames are uniform: every frame of the small source is drawn.
  EXPECT_EQ(std::get<0>(at::_unique(idx.masked_select(idx >= 90))).numel(), 10);
  // Without sources: uniform over the frames.
  d.sources.clear();
  EXPECT_NEAR((draw_training_frames(d, 20000) >= 90).to(torch::kDouble).mean().item<double>(), 0.1, 0.01);
}

TEST(PartDrop, HidesOneWholePartPerSampleAndNothingElse) {
  const auto& names = fit_test::body().keypoint_regressors.at("wholebody65").names;
  auto masks = part_drop_masks(names);
  ASSERT_EQ(masks.sizes(), (std::vector<int64_t>{6, 65}));
  EXPECT_EQ(masks[0].sum().item<int64_t>(), 42);  // both hands
  EXPECT_EQ(masks[3].sum().item<int64_t>(), 6);   // both feet
  EXPECT_TRUE(torch::equal(masks[1].logical_or(masks[2]), masks[0]));
  PoseData d;
  torch::manual_seed(5);
  d.train = random_body_poses(64, torch::zeros({52, 3}));
  d.train_has_hands = torch::ones({64}, torch::kBool);
  AugmentOptions a;
  a.occlusion_max = 0, a.outlier_prob = 0, a.synthetic_fraction = 0;
  a.part_drop = 1.0;
  auto rest = rest_joints(fit_test::body(), torch::zeros({1, 16})).squeeze(0).to(torch::kFloat);
  auto b = make_training_batch(d, 400, fit_test::subset(), rest, 16, a, at::kCPU, masks);
  // Every sample misses exactly one event's keypoints.
  auto hidden = b.visible.logical_not();                                                   // [B, K]
  auto same = (hidden.unsqueeze(1) == masks.unsqueeze(0)).all(2);                          // [B, 6]
  EXPECT_TRUE(same.any(1).all().item<bool>());
  auto share = same.to(torch::kDouble).mean(0);  // both hands 1/4, each hand 1/8, feet 1/4, each side 1/8
  const double expect[] = {0.25, 0.125, 0.125, 0.25, 0.125, 0.125};
  for (int e = 0; e < 6; ++e) EXPECT_NEAR(share[e].item<double>(), expect[e], 0.06) << "event " << e;
  a.part_drop = 0.0;
  auto full = make_training_batch(d, 50, fit_test::subset(), rest, 16, a, at::kCPU, masks);
  EXPECT_TRUE(full.visible.all().item<bool>());
  a.part_drop = 0.5;
  EXPECT_THROW(make_training_batch(d, 8, fit_test::subset(), rest, 16, a, at::kCPU, masks.slice(1, 0, 60)), Error);
}

}  // namespace
}  // namespace skelformer
