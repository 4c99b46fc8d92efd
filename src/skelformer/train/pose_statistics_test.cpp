#include "skelformer/train/pose_statistics.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

TEST(PoseStatistics, MeanPoseOfDataAndMirrorIsSymmetric) {
  torch::manual_seed(4);
  const auto& perm = smplh_flip_permutation();
  auto R = axis_angle_to_matrix(torch::randn({6, 52, 3}) * 0.5);
  auto M = mirror_rotations(R, perm);
  // The mean over data + mirror is its own mirror.
  auto mean = mean_pose(torch::cat({R, M}));
  EXPECT_TRUE(torch::allclose(mirror_rotations(mean.unsqueeze(0), perm).squeeze(0), mean, 1e-4, 1e-4));
}

TEST(PoseStatistics, SyntheticPosesAreRotationsWithinLimits) {
  torch::manual_seed(5);
  auto rest = torch::zeros({52, 3});
  for (int j = 22; j < 52; ++j) rest[j] = torch::tensor({j < 37 ? 0.01f * (j - 21) : -0.01f * (j - 36), 0.0f, 0.0f});
  auto R = random_body_poses(64, rest);
  ASSERT_EQ(R.sizes(), (std::vector<int64_t>{64, 52, 3, 3}));
  auto RtR = torch::matmul(R.transpose(-1, -2), R);
  EXPECT_TRUE(torch::allclose(RtR, torch::eye(3).expand_as(RtR), 1e-4, 1e-4));
  // Knee angle within [0, 135] degrees.
  auto knee = matrix_to_axis_angle(R.select(1, 4)).norm(2, -1);
  EXPECT_LE(knee.max().item<float>(), 135.0f * M_PI / 180.0f + 1e-3f);
  EXPECT_TRUE(torch::allclose(R.select(1, 0), torch::eye(3).expand({64, 3, 3})));
  // Limits are mirror symmetric.
  auto lim = smplh_joint_limits();
  EXPECT_FLOAT_EQ(lim[16][2][0].item<float>(), -lim[17][2][1].item<float>());
}

}  // namespace
}  // namespace skelformer
