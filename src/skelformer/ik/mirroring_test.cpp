#include "skelformer/ik/mirroring.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

TEST(Mirroring, IsAnInvolutionOfRotations) {
  torch::manual_seed(4);
  const auto& perm = smplh_flip_permutation();
  auto R = axis_angle_to_matrix(torch::randn({6, 52, 3}) * 0.5);
  auto M = mirror_rotations(R, perm);
  EXPECT_TRUE(torch::allclose(mirror_rotations(M, perm), R, 1e-6, 1e-6));
  EXPECT_TRUE(torch::allclose(torch::det(M), torch::ones({6, 52}), 1e-5, 1e-5));
  // Mirroring the axis-angle of a rotation negates y and z.
  auto aa = matrix_to_axis_angle(M.select(1, 0));
  auto aa0 = matrix_to_axis_angle(R.select(1, 0));
  EXPECT_TRUE(torch::allclose(aa, aa0 * torch::tensor({1.0f, -1.0f, -1.0f}), 1e-4, 1e-4));
}

TEST(Mirroring, PointsNegateXAndSwapSides) {
  const std::vector<int64_t> perm = {0, 2, 1};
  auto p = torch::tensor({1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f, 7.0f, 8.0f, 9.0f}).view({1, 3, 3});
  auto m = mirror_points(p, perm);
  EXPECT_TRUE(torch::equal(m, torch::tensor({-1.0f, 2.0f, 3.0f, -7.0f, 8.0f, 9.0f, -4.0f, 5.0f, 6.0f}).view({1, 3, 3})));
  EXPECT_TRUE(torch::equal(mirror_points(m, perm), p));
  auto c = torch::tensor({0.1f, 0.2f, 0.3f}).view({1, 3});
  EXPECT_TRUE(torch::equal(permute_points(c, perm), torch::tensor({0.1f, 0.3f, 0.2f}).view({1, 3})));
}

}  // namespace
}  // namespace skelformer
