#include "skelformer/io/motion_bvh.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>

#include "skelformer/body/body.h"
#include "skelformer/body/family_skeleton.h"
#include "skelformer/body/kinematics.h"
#include "skelformer/body/test_bodies.h"
#include "skelformer/core/check.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

// Intrinsic Z-Y-X Euler angles [..., 3] (z, y, x) -> Rz Ry Rx.
at::Tensor euler_zyx_to_matrix(const at::Tensor& e) {
  auto axis = [&](int64_t i, int64_t a) {
    auto aa = torch::zeros(e.sizes(), e.options());
    aa.select(-1, a).copy_(e.select(-1, i));
    return axis_angle_to_matrix(aa);
  };
  return torch::matmul(torch::matmul(axis(0, 2), axis(1, 1)), axis(2, 0));
}

TEST(MotionBvh, EulerZyxRoundTripsIncludingGimbalLock) {
  torch::manual_seed(2);
  auto R = axis_angle_to_matrix(torch::randn({200, 3}, torch::kDouble) * 1.5);
  EXPECT_TRUE(torch::allclose(euler_zyx_to_matrix(matrix_to_euler_zyx(R)), R, 1e-9, 1e-9));
  auto locked = torch::tensor({{0.3, M_PI / 2, -0.4}, {-1.0, -M_PI / 2, 0.2}}, torch::kDouble);
  auto Rl = euler_zyx_to_matrix(locked);
  auto e = matrix_to_euler_zyx(Rl);
  EXPECT_TRUE(torch::allclose(euler_zyx_to_matrix(e), Rl, 1e-7, 1e-7));
  EXPECT_NEAR(e[0][0].item<double>(), 0.0, 1e-12);  // z = 0 at the lock
}

// The BVH, written as text and read back by the project's reader, gives the body's FK joints.
TEST(MotionBvh, ReadBackReproducesTheJoints) {
  torch::manual_seed(3);
  const auto& parents = family_parents(BodyFamily::kSMPLH);
  const auto& names = family_joint_names(BodyFamily::kSMPLH);
  const int64_t F = 6, J = 52;
  auto rest = torch::randn({J, 3}, torch::kDouble) * 0.2;
  auto R = axis_angle_to_matrix(torch::randn({F, J, 3}, torch::kDouble) * 0.8);
  R[1].select(0, 4).copy_(axis_angle_to_matrix(torch::tensor({0.0, M_PI / 2, 0.0}, torch::kDouble)));  // a lock
  auto root = torch::randn({F, 3}, torch::kDouble);
  auto bvh = skeleton_motion_to_bvh(R, root, rest, parents, names, 30.0, BvhExportOptions{});
  auto back = parse_bvh(format_bvh(bvh), "written BVH");
  ASSERT_EQ(back.joints.size(), 52u);
  EXPECT_EQ(back.num_frames, F);
  EXPECT_NEAR(back.fps(), 30.0, 1e-6);
  auto pose = bvh_forward(back);  // file order, centimetres
  auto G = forward_kinematics(parents, R, rest.unsqueeze(0).expand({F, J, 3}));
  auto joints = G.slice(2, 0, 3).select(3, 3) + root.unsqueeze(1) - rest[0];  // the root at `root`
  for (int64_t j = 0; j < J; ++j) {
    const int b = back.index(names[j]);
    ASSERT_GE(b, 0) << names[j];
    EXPECT_EQ(back.joints[b].parent < 0 ? -1 : back.index(names[parents[j]]), back.joints[b].parent) << names[j];
    auto err = (pose.positions.select(1, b) / 100.0 - joints.select(1, j)).norm(2, -1).max().item<double>();
    EXPECT_LT(err, 1e-4) << names[j];
    EXPECT_TRUE(torch::allclose(pose.local_rotations.select(1, b), R.select(1, j), 1e-5, 1e-5)) << names[j];
  }
  // Bad input is an error, not a file.
  EXPECT_THROW(skeleton_motion_to_bvh(R, root, rest, parents, names, 0.0, {}), Error);
  auto nan = root.clone();
  nan[2][1] = NAN;
  EXPECT_THROW(skeleton_motion_to_bvh(R, nan, rest, parents, names, 30.0, {}), Error);
}

TEST(MotionBvh, SequenceOnABodyUsesItsShapeAndTranslation) {
  auto body = testing_bodies::random_body(BodyFamily::kSMPLH);
  torch::manual_seed(4);
  MotionSequence m;
  m.poses = torch::randn({3, 156}, torch::kDouble) * 0.3;
  m.trans = torch::randn({3, 3}, torch::kDouble);
  m.betas = torch::randn({16}, torch::kDouble);
  m.fps = 60;
  BvhExportOptions o;
  o.units_per_metre = 1.0;
  auto back = parse_bvh(format_bvh(motion_to_bvh(m, body, o)), "written BVH");
  auto pose = bvh_forward(back);
  ForwardOptions fo;
  fo.vertices = false;
  auto out = forward(body, axis_angle_to_matrix(m.poses.view({3, 52, 3})).to(torch::kFloat),
                     m.betas.to(torch::kFloat).unsqueeze(0), m.trans.to(torch::kFloat), fo);
  const auto& names = family_joint_names(BodyFamily::kSMPLH);
  for (int64_t j = 0; j < 52; ++j) {
    auto err = (pose.positions.select(1, back.index(names[j])) - out.joints.select(1, j).to(torch::kDouble))
                   .norm(2, -1).max().item<double>();
    EXPECT_LT(err, 1e-4) << names[j];
  }
  m.fps = 0;
  EXPECT_THROW(motion_to_bvh(m, body, o), Error);
}

}  // namespace
}  // namespace skelformer
