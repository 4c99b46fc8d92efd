// Tests of the training batch's pose sampling: limb mixing between data frames.
#include "skelformer/ik/training_batch.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <set>

#include "skelformer/core/check.h"
#include "skelformer/geometry/rotation.h"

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

}  // namespace
}  // namespace skelformer
