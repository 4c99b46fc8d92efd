// FK + LBS on hand-built models against hand-computed numbers; shapes, errors, layouts, gradients, devices.
#include "skelformer/body/body.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "skelformer/body/family_skeleton.h"
#include "skelformer/body/kinematics.h"
#include "skelformer/body/test_bodies.h"
#include "skelformer/core/check.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

using testing_bodies::two_bone;

at::Tensor rot(double x, double y, double z, at::ScalarType dt = at::kDouble) {
  return axis_angle_to_matrix(at::tensor({x, y, z}, at::TensorOptions().dtype(dt)));
}

// Root Rz(90 deg), joint 1 Rz(90 deg), joint 2 Rx(90 deg); trans (0, 0, 1).
at::Tensor two_bone_pose(at::ScalarType dt = at::kDouble) {
  const double h = M_PI / 2;
  return at::stack({rot(0, 0, h, dt), rot(0, 0, h, dt), rot(h, 0, 0, dt)}).unsqueeze(0);  // [1, 3, 3, 3]
}

void expect_near(const at::Tensor& got, const std::vector<double>& want, double tol, const char* what) {
  auto g = got.to(at::kCPU, at::kDouble).contiguous().view(-1);
  ASSERT_EQ(g.numel(), int64_t(want.size())) << what;
  for (size_t i = 0; i < want.size(); ++i) EXPECT_NEAR(g[i].item<double>(), want[i], tol) << what << " [" << i << "]";
}

void check_two_bone(at::Device dev) {
  auto m = two_bone().to(dev);
  auto trans = at::tensor({0., 0., 1.}, at::kDouble).to(dev).view({1, 3});
  auto out = forward(m, two_bone_pose().to(dev), at::Tensor(), trans);
  ASSERT_EQ(out.joints.sizes(), (std::vector<int64_t>{1, 3, 3}));
  ASSERT_EQ(out.vertices.sizes(), (std::vector<int64_t>{1, 5, 3}));
  ASSERT_EQ(out.transforms.sizes(), (std::vector<int64_t>{1, 3, 4, 4}));
  EXPECT_EQ(out.vertices.device().type(), dev.type());
  // By hand: G0 = [Rz90 | 0], G1 = G0 [Rz90 | (1,0,0)] = [Rz180 | (0,1,0)], G2 = G1 [Rx90 | (1,0,0)] =
  // [Rz180 Rx90 | (-1,1,0)]; plus trans.
  expect_near(out.joints, {0, 0, 1, 0, 1, 1, -1, 1, 1}, 1e-12, "joints");
  // Vertex 3 = 0.5 A1 v3 + 0.5 A2 v3 = 0.5 (-0.5, 0.5, 0) + 0.5 (-0.5, 1, 0.5); vertex 4 = posedirs shifts it
  // by (R2 - I)[1][2] = -1 in y to (2, 0, 0) = j2's position -> (-1, 1, 0).
  expect_near(out.vertices, {0, 0, 1, 0, 1, 1, -1, 1, 1, -0.5, 0.75, 1.25, -1, 1, 1}, 1e-12, "vertices");
  expect_near(out.transforms.select(1, 2), {-1, 0, 0, -1, 0, 0, 1, 1, 0, 1, 0, 1, 0, 0, 0, 1}, 1e-12,
              "world_from_joint 2");
  // Without pose blend shapes vertex 4 = A2 (2, 1, 0) = Rz180 Rx90 (0, 1, 0) + (-1, 1, 0) = (-1, 1, 1), + trans.
  ForwardOptions plain;
  plain.pose_blendshapes = false;
  auto out2 = forward(m, two_bone_pose().to(dev), at::Tensor(), trans, plain);
  expect_near(out2.vertices.select(1, 4), {-1, 1, 2}, 1e-12, "vertex 4 without pose blend shapes");
}

TEST(BodyForward, TwoBoneMatchesHandComputedNumbers) { check_two_bone(at::kCPU); }

TEST(BodyForward, TwoBoneMatchesHandComputedNumbers_CUDA) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device";
  check_two_bone(at::kCUDA);
}

TEST(BodyForward, ZeroPoseGivesTemplateAndRestJoints) {
  auto m = two_bone();
  auto R = at::eye(3, at::kDouble).expand({2, 3, 3, 3});
  auto out = forward(m, R, at::Tensor(), at::Tensor());
  EXPECT_TRUE(at::allclose(out.vertices, m.v_template.expand({2, 5, 3})));
  EXPECT_TRUE(at::allclose(out.joints, out.rest_joints));
}

TEST(BodyForward, BetasMoveJointsAndArePaddedNotTruncated) {
  auto m = two_bone();
  auto b1 = at::tensor({0.5}, at::kDouble).view({1, 1});  // S' = 1 < S = 2: zero-padded
  expect_near(rest_joints(m, b1), {0, 0, 0, 1.5, 0, 0, 2, 0, 0}, 1e-12, "rest joints");
  expect_near(shaped_vertices(m, b1).select(1, 1), {1.5, 0, 0}, 1e-12, "shaped vertex 1");
  EXPECT_EQ(pad_betas(m, b1, "t").size(1), 2);
  auto b3 = at::zeros({1, 3}, at::kDouble);
  try {
    rest_joints(m, b3);
    FAIL() << "3 betas for S = 2 must be rejected";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("betas has 3 components"), std::string::npos) << e.what();
  }
  auto R = two_bone_pose();
  EXPECT_THROW(forward(m, R, b3, at::Tensor()), Error);
}

TEST(BodyForward, SharedAndPerFrameBetasAgree) {
  auto m = two_bone();
  auto R = at::cat({two_bone_pose(), at::eye(3, at::kDouble).expand({1, 3, 3, 3})});  // [2, 3, 3, 3]
  auto b = at::tensor({0.3, -0.2}, at::kDouble);
  auto shared = forward(m, R, b, at::tensor({0.1, 0.2, 0.3}, at::kDouble));
  auto per = forward(m, R, b.expand({2, 2}), at::tensor({0.1, 0.2, 0.3}, at::kDouble).expand({2, 3}));
  EXPECT_TRUE(at::allclose(shared.vertices, per.vertices));
  EXPECT_TRUE(at::allclose(shared.joints, per.joints));
  EXPECT_EQ(shared.rest_joints.size(0), 2);
}

TEST(BodyForward, JointsInBatchesAreTheJointsOfOneCall) {
  auto m = two_bone();
  const int64_t B = 23;
  auto poses = at::randn({B, 9}, at::kDouble) * 0.7;
  auto trans = at::randn({B, 3}, at::kDouble);
  auto betas = at::randn({B, 2}, at::kDouble);
  auto shared = at::tensor({0.3, -0.2}, at::kDouble);
  for (bool per_frame : {false, true}) {
    const at::Tensor& b = per_frame ? betas : shared;
    ForwardOptions fo;
    fo.vertices = false;
    const at::Tensor whole = forward_axis_angle(m, poses, b, trans, fo).joints;
    for (int64_t batch : {1, 5, 23, 100}) {
      SCOPED_TRACE(batch);
      const at::Tensor j = joints_axis_angle(m, poses, b, trans, true, batch);
      ASSERT_EQ(j.sizes(), whole.sizes());
      EXPECT_TRUE(at::equal(j, whole));
    }
  }
  // Shared trans ([3]) and none.
  EXPECT_TRUE(at::equal(joints_axis_angle(m, poses, shared, at::tensor({0.1, 0.2, 0.3}, at::kDouble), true, 4),
                        forward_axis_angle(m, poses, shared, at::tensor({0.1, 0.2, 0.3}, at::kDouble)).joints));
  EXPECT_TRUE(at::equal(joints_axis_angle(m, poses, shared, at::Tensor(), true, 4),
                        forward_axis_angle(m, poses, shared, at::Tensor()).joints));
  EXPECT_THROW(joints_axis_angle(m, poses.view({-1}), shared, at::Tensor()), Error);
  EXPECT_THROW(joints_axis_angle(m, poses, shared, at::Tensor(), true, 0), Error);
}

TEST(BodyForward, LeadingBatchDimsAreKept) {
  auto m = two_bone();
  auto R = two_bone_pose().expand({2, 4, 3, 3, 3});
  auto out = forward(m, R, at::zeros({2, 4, 2}, at::kDouble), at::zeros({2, 4, 3}, at::kDouble));
  EXPECT_EQ(out.vertices.sizes(), (std::vector<int64_t>{2, 4, 5, 3}));
  EXPECT_EQ(out.joints.sizes(), (std::vector<int64_t>{2, 4, 3, 3}));
  EXPECT_EQ(out.transforms.sizes(), (std::vector<int64_t>{2, 4, 3, 4, 4}));
  auto single = forward(m, two_bone_pose(), at::Tensor(), at::Tensor());
  EXPECT_TRUE(at::allclose(out.vertices[1][3], single.vertices[0]));
}

TEST(BodyForward, BadShapesGiveNamedErrors) {
  auto m = two_bone();
  auto expect_msg = [](auto fn, const std::string& needle) {
    try {
      fn();
      ADD_FAILURE() << "expected an Error mentioning '" << needle << "'";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_msg([&] { forward(m, at::zeros({1, 4, 3, 3}, at::kDouble), {}, {}); }, "rotations has shape [1, 4, 3, 3]");
  expect_msg([&] { forward(m, two_bone_pose(), at::zeros({3, 2}, at::kDouble), {}); }, "betas has shape [3, 2]");
  expect_msg([&] { forward(m, two_bone_pose(), {}, at::zeros({1, 2}, at::kDouble)); }, "trans has shape");
  expect_msg([&] { forward_axis_angle(m, at::zeros({1, 10}, at::kDouble), {}, {}); }, "poses has 10 values");
  expect_msg([&] { regress_keypoints(m, "coco17", m.v_template.unsqueeze(0)); }, "no keypoint regressor 'coco17'");
}

TEST(BodyForward, FloatAndDoubleAgree) {
  auto m = testing_bodies::random_body(BodyFamily::kSMPLH, 80, 16, 3);
  torch::manual_seed(4);
  auto poses = 0.4 * torch::randn({3, 156});
  auto betas = torch::randn({3, 16});
  auto f = forward_axis_angle(m, poses, betas, {});
  auto d = forward_axis_angle(m, poses.to(at::kDouble), betas.to(at::kDouble), {});
  EXPECT_EQ(f.vertices.scalar_type(), at::kFloat);
  EXPECT_EQ(d.vertices.scalar_type(), at::kDouble);
  EXPECT_LT((f.vertices.to(at::kDouble) - d.vertices).abs().max().item<double>(), 1e-5);
}

TEST(Kinematics, LevelsAndPerJointAgreeOnEveryFamily) {
  for (auto fam : {BodyFamily::kSMPL, BodyFamily::kSMPLH, BodyFamily::kSMPLX}) {
    SCOPED_TRACE(family_name(fam));
    const auto& par = family_parents(fam);
    const int64_t J = int64_t(par.size());
    torch::manual_seed(5);
    auto R = axis_angle_to_matrix(0.5 * torch::randn({4, J, 3}, torch::kDouble));
    auto rest = torch::randn({4, J, 3}, torch::kDouble);
    auto a = forward_kinematics(par, R, rest, FkMethod::kLevels);
    auto b = forward_kinematics(par, R, rest, FkMethod::kPerJoint);
    EXPECT_LT((a - b).abs().max().item<double>(), 1e-12);
    // Depth of SMPL+H's finger tips: pelvis, spine1..3, collar, shoulder, elbow, wrist, three finger joints.
    if (fam == BodyFamily::kSMPLH) EXPECT_EQ(joint_depths(par)[36], 10);
  }
  EXPECT_THROW(joint_depths({-1, 1}), Error);
}

TEST(PoseLayouts, ConversionsMapSharedJointsAndZeroTheRest) {
  auto smplh = torch::arange(156, torch::kFloat).view({1, 156}) + 1;
  auto smplx = convert_poses(smplh, BodyFamily::kSMPLH, BodyFamily::kSMPLX);
  ASSERT_EQ(smplx.size(1), 165);
  EXPECT_TRUE(at::equal(smplx.narrow(1, 0, 66), smplh.narrow(1, 0, 66)));
  EXPECT_EQ(smplx.narrow(1, 66, 9).abs().sum().item<float>(), 0.f);  // jaw, eyes
  EXPECT_TRUE(at::equal(smplx.narrow(1, 75, 90), smplh.narrow(1, 66, 90)));
  EXPECT_TRUE(at::equal(convert_poses(smplx, BodyFamily::kSMPLX, BodyFamily::kSMPLH), smplh));
  auto smpl = convert_poses(smplh, BodyFamily::kSMPLH, BodyFamily::kSMPL);
  ASSERT_EQ(smpl.size(1), 72);
  EXPECT_TRUE(at::equal(smpl.narrow(1, 0, 66), smplh.narrow(1, 0, 66)));
  EXPECT_EQ(smpl.narrow(1, 66, 6).abs().sum().item<float>(), 0.f);
  EXPECT_EQ(pose_family_of_width(165), BodyFamily::kSMPLX);
  EXPECT_THROW(pose_family_of_width(100), Error);
  // A 72-value SMPL pose drives a 52-joint model with the hands at rest.
  auto m = testing_bodies::random_body(BodyFamily::kSMPLH, 40, 16, 2);
  auto R = poses_to_rotations(m, 0.1 * torch::ones({2, 72}));
  ASSERT_EQ(R.sizes(), (std::vector<int64_t>{2, 52, 3, 3}));
  EXPECT_TRUE(at::allclose(R.narrow(1, 22, 30), at::eye(3).expand({2, 30, 3, 3})));
}

TEST(FamilySkeleton, NamesAndTrees) {
  EXPECT_EQ(family_joint_names(BodyFamily::kSMPLH)[22], "left_index1");
  EXPECT_EQ(family_joint_names(BodyFamily::kSMPLH)[51], "right_thumb3");
  EXPECT_EQ(family_parents(BodyFamily::kSMPLH)[37], 21);
  EXPECT_EQ(family_joint_names(BodyFamily::kSMPLX)[22], "jaw");
  EXPECT_EQ(family_parents(BodyFamily::kSMPLX)[25], 20);
  EXPECT_EQ(family_joint_names(BodyFamily::kSMPL)[23], "right_hand");
}

void check_gradients(at::Device dev) {
  auto m = testing_bodies::random_body(BodyFamily::kSMPLH, 60, 16, 7).to(dev);
  torch::manual_seed(8);
  auto poses = (0.5 * torch::randn({2, 156}, torch::kDouble)).to(dev).requires_grad_(true);
  auto betas = torch::randn({2, 16}, torch::kDouble).to(dev).requires_grad_(true);
  auto trans = torch::randn({2, 3}, torch::kDouble).to(dev).requires_grad_(true);
  auto out = forward_axis_angle(m, poses, betas, trans);
  auto w = torch::randn_like(out.vertices);
  auto loss = (out.vertices * w).sum() + out.joints.square().sum();
  auto g = torch::autograd::grad({loss}, {poses, betas, trans});
  for (const auto& t : g) {
    ASSERT_TRUE(t.defined());
    EXPECT_TRUE(torch::isfinite(t).all().item<bool>());
    EXPECT_GT(t.abs().sum().item<double>(), 0.0);
  }
  // Central finite differences on a few pose and shape coordinates (double precision).
  auto f = [&](const at::Tensor& p, const at::Tensor& b) {
    auto o = forward_axis_angle(m, p, b, trans.detach());
    return ((o.vertices * w).sum() + o.joints.square().sum()).item<double>();
  };
  const double eps = 1e-6;
  for (int64_t k : {0, 5, 61, 100, 155}) {
    auto d = torch::zeros_like(poses);
    d.view(-1)[k] = eps;
    double fd = (f(poses.detach() + d, betas.detach()) - f(poses.detach() - d, betas.detach())) / (2 * eps);
    EXPECT_NEAR(g[0].view(-1)[k].item<double>(), fd, 1e-5 * std::max(1.0, std::abs(fd))) << "pose " << k;
  }
  for (int64_t k : {0, 15, 20}) {
    auto d = torch::zeros_like(betas);
    d.view(-1)[k] = eps;
    double fd = (f(poses.detach(), betas.detach() + d) - f(poses.detach(), betas.detach() - d)) / (2 * eps);
    EXPECT_NEAR(g[1].view(-1)[k].item<double>(), fd, 1e-5 * std::max(1.0, std::abs(fd))) << "beta " << k;
  }
}

TEST(BodyForward, GradientsMatchFiniteDifferences) { check_gradients(at::kCPU); }

TEST(BodyForward, GradientsMatchFiniteDifferences_CUDA) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device";
  check_gradients(at::kCUDA);
}

TEST(MeshVolume, UnitCubeAndOrientation) {
  auto v = torch::tensor({0., 0., 0., 1., 0., 0., 1., 1., 0., 0., 1., 0., 0., 0., 1., 1., 0., 1., 1., 1., 1., 0., 1., 1.},
                         torch::kDouble).view({1, 8, 3});
  // Counter-clockwise seen from outside.
  auto f = torch::tensor({0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4,
                          1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6, 3, 0, 4, 3, 4, 7}, torch::kLong).view({12, 3});
  EXPECT_NEAR(mesh_volume(v, f).item<double>(), 1.0, 1e-12);
  EXPECT_NEAR(mesh_volume(2 * v + 3, f).item<double>(), 8.0, 1e-12);
  EXPECT_NEAR(mesh_volume(v, f.flip(1)).item<double>(), -1.0, 1e-12);
}

}  // namespace
}  // namespace skelformer
