#include "skelformer/fit/body_subset.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/fit/fit_test_support.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

TEST(BodySubset, MatchesBodyForwardAndRegressor) {
  torch::manual_seed(0);
  BodySubset sub(fit_test::body(), "wholebody65", 300);
  auto R = fit_test::random_poses(3);
  R.select(1, 0).copy_(axis_angle_to_matrix(torch::randn({3, 3})));
  auto betas = torch::randn({3, 16});
  auto out = sub.forward(R, betas);
  auto ref = forward(fit_test::body(), R, betas, at::Tensor());
  auto kp = regress_keypoints(fit_test::body(), "wholebody65", ref.vertices);
  EXPECT_TRUE(torch::allclose(out.joints, ref.joints, 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(out.keypoints, kp, 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(out.vertices, ref.vertices.index_select(1, sub.loss_vertex_index()), 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(out.global_rotations, ref.transforms.slice(2, 0, 3).slice(3, 0, 3), 1e-5, 1e-5));
  EXPECT_THROW(BodySubset(fit_test::body(), "no_such_layout", 10), Error);
}

TEST(BodySubset, OneShapeForwardMatchesTheFullForward) {
  torch::manual_seed(1);
  BodySubset sub(fit_test::body(), "wholebody65", 1);
  ASSERT_FALSE(sub.has_pose_correctives());  // the default body: the keypoints come from the skinning parts
  auto R = fit_test::random_poses(64);
  R.select(1, 0).copy_(axis_angle_to_matrix(torch::randn({64, 3})));
  auto betas = torch::randn({16});
  auto fast = sub.forward_one_shape(R, betas, sub.keypoint_skinning(betas));
  auto full = sub.forward(R, betas.unsqueeze(0).expand({64, 16}));
  EXPECT_TRUE(torch::allclose(fast.keypoints, full.keypoints, 1e-4, 2e-5));
  EXPECT_TRUE(torch::allclose(fast.joints, full.joints, 1e-4, 1e-6));
  EXPECT_TRUE(torch::allclose(fast.global_rotations, full.global_rotations, 1e-5, 1e-6));
  EXPECT_FALSE(fast.vertices.defined());
}

}  // namespace
}  // namespace skelformer
