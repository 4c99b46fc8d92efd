// Rotation conversions: round trips (incl. angles 0, near 0, pi, near pi), orthonormality, quaternion
// conventions, 6D, device/dtype handling and bad input.
#include "skelformer/geometry/rotation.h"

#include <gtest/gtest.h>

#include <cmath>

#include "skelformer/core/check.h"
#include "skelformer/geometry/geometry_test_util.h"

namespace skelformer {
namespace {

using testing_geometry::AllCloseTo;
using testing_geometry::IsRotation;

const auto kD = torch::TensorOptions().dtype(torch::kDouble);

// Unit axes times a list of hard angles: 0, tiny, small, medium, near pi, exactly pi.
at::Tensor hard_axis_angles() {
  torch::manual_seed(3);
  std::vector<double> angles = {0.0, 1e-12, 1e-8, 1e-5, 1e-3, 9.9e-3, 1.01e-2, 0.5, 1.0, 2.0, 3.0,
                                M_PI - 1e-3, M_PI - 1e-6, M_PI};
  auto axes = torch::randn({(int64_t)angles.size(), 3}, kD);
  axes = axes / axes.norm(2, -1, true);
  return axes * torch::tensor(angles, kD).unsqueeze(-1);
}

// Reference Rodrigues in closed form (no series), valid away from 0.
at::Tensor rodrigues_reference(const at::Tensor& aa) {
  auto t = aa.norm(2, -1, true).unsqueeze(-1);
  auto K = skew_matrix(aa / aa.norm(2, -1, true));
  auto I = torch::eye(3, aa.options());
  return I + t.sin() * K + (1 - t.cos()) * torch::matmul(K, K);
}

TEST(AxisAngle, MatrixMatchesClosedFormAndIsRotation) {
  auto aa = torch::randn({64, 3}, kD);
  auto R = axis_angle_to_matrix(aa);
  EXPECT_THAT(R, IsRotation(1e-12));
  EXPECT_THAT(R, AllCloseTo(rodrigues_reference(aa), 1e-12));
  EXPECT_THAT(axis_angle_to_matrix(torch::zeros({2, 3}, kD)), AllCloseTo(torch::eye(3, kD).expand({2, 3, 3}), 0.0));
}

TEST(AxisAngle, RoundTripThroughMatrixAtHardAngles) {
  auto aa = hard_axis_angles();
  auto R = axis_angle_to_matrix(aa);
  EXPECT_THAT(R, IsRotation(1e-12));
  auto back = matrix_to_axis_angle(R);
  // The matrices agree everywhere (at exactly pi the axis sign is free).
  EXPECT_THAT(axis_angle_to_matrix(back), AllCloseTo(R, 1e-10));
  // Below pi - 1e-3 the vectors themselves agree.
  auto n = aa.size(0) - 2;
  EXPECT_THAT(back.slice(0, 0, n), AllCloseTo(aa.slice(0, 0, n), 1e-9));
  // Near pi: the angle is right and the axis is right up to sign.
  auto ang = back.norm(2, -1);
  EXPECT_NEAR(ang[n].item<double>(), M_PI - 1e-6, 1e-7);
  EXPECT_NEAR(ang[n + 1].item<double>(), M_PI, 1e-7);
  auto cosax = (back[n + 1] * aa[n + 1]).sum().abs() / (M_PI * M_PI);
  EXPECT_NEAR(cosax.item<double>(), 1.0, 1e-9);
}

TEST(AxisAngle, SmallAnglesKeepRelativePrecisionInFloat32) {
  auto aa = torch::tensor({{1e-7, -2e-7, 3e-7}, {2e-3, 1e-3, -4e-3}}, torch::kFloat);
  auto back = matrix_to_axis_angle(axis_angle_to_matrix(aa));
  EXPECT_EQ(back.dtype(), torch::kFloat);
  // Off-diagonal entries carry the small angle, so it survives the round trip to float precision.
  EXPECT_LT(((back - aa).abs() / aa.abs()).max().item<double>(), 2e-2);
  auto ref = matrix_to_axis_angle(axis_angle_to_matrix(aa.to(torch::kDouble)));
  EXPECT_THAT(ref, AllCloseTo(aa.to(torch::kDouble), 1e-12));
}

TEST(AxisAngle, GradientsFiniteAtZeroAndMatchFiniteDifferences) {
  auto C = torch::randn({3, 3}, kD);
  auto f = [&](const at::Tensor& a) { return (axis_angle_to_matrix(a) * C).sum(); };
  for (auto a : {torch::zeros({3}, kD), torch::tensor({1e-6, 0.0, -2e-6}, kD), torch::tensor({0.3, -1.2, 0.7}, kD)}) {
    auto g = testing_geometry::autograd_gradient(f, a);
    EXPECT_TRUE(torch::isfinite(g).all().item<bool>());
    EXPECT_THAT(g, AllCloseTo(testing_geometry::numeric_gradient(f, a, 1e-6), 1e-7));
  }
  // matrix_to_axis_angle at the identity and near pi.
  auto h = [&](const at::Tensor& a) { return (matrix_to_axis_angle(axis_angle_to_matrix(a)) * C[0]).sum(); };
  for (auto a : {torch::zeros({3}, kD), torch::tensor({0.0, 0.0, M_PI - 1e-2}, kD)}) {
    auto g = testing_geometry::autograd_gradient(h, a);
    EXPECT_TRUE(torch::isfinite(g).all().item<bool>());
    EXPECT_THAT(g, AllCloseTo(testing_geometry::numeric_gradient(h, a, 1e-7), 1e-5));
  }
}

TEST(Quaternion, ConventionIsWxyzAndMatchesMatrix) {
  // 90 degrees about z: q = (cos 45, 0, 0, sin 45), R maps x to y.
  auto q = torch::tensor({std::sqrt(0.5), 0.0, 0.0, std::sqrt(0.5)}, kD);
  auto R = quaternion_to_matrix(q);
  auto ex = torch::tensor({1.0, 0.0, 0.0}, kD);
  EXPECT_THAT(torch::matmul(R, ex), AllCloseTo(torch::tensor({0.0, 1.0, 0.0}, kD), 1e-15));
  EXPECT_THAT(axis_angle_to_quaternion(torch::tensor({0.0, 0.0, M_PI / 2}, kD)), AllCloseTo(q, 1e-15));
  // Non-unit quaternions are normalised.
  EXPECT_THAT(quaternion_to_matrix(q * 3.0), AllCloseTo(R, 1e-15));
}

TEST(Quaternion, RoundTripsAtHardAngles) {
  auto aa = hard_axis_angles();
  auto q = axis_angle_to_quaternion(aa);
  EXPECT_THAT(q.norm(2, -1), AllCloseTo(torch::ones({aa.size(0)}, kD), 1e-14));
  EXPECT_THAT(quaternion_to_matrix(q), AllCloseTo(axis_angle_to_matrix(aa), 1e-12));
  auto n = aa.size(0) - 1;  // all but exactly pi
  EXPECT_THAT(quaternion_to_axis_angle(q).slice(0, 0, n), AllCloseTo(aa.slice(0, 0, n), 1e-9));
  // q and -q are the same rotation.
  EXPECT_THAT(quaternion_to_axis_angle(-q).slice(0, 0, n), AllCloseTo(aa.slice(0, 0, n), 1e-9));
  // Matrix -> quaternion gives w >= 0 and the same rotation.
  auto q2 = matrix_to_quaternion(quaternion_to_matrix(q));
  EXPECT_TRUE((q2.select(-1, 0) >= 0).all().item<bool>());
  EXPECT_THAT(quaternion_to_matrix(q2), AllCloseTo(quaternion_to_matrix(q), 1e-12));
  EXPECT_THAT(q2.slice(0, 0, n - 2), AllCloseTo(q.slice(0, 0, n - 2), 1e-12));
}

TEST(Quaternion, RandomRotationsAllBranchesOfMatrixToQuaternion) {
  torch::manual_seed(5);
  auto q = torch::randn({2000, 4}, kD);
  q = q / q.norm(2, -1, true);
  q = q * torch::where(q.select(-1, 0) < 0, -1.0, 1.0).unsqueeze(-1);
  auto R = quaternion_to_matrix(q);
  EXPECT_THAT(R, IsRotation(1e-12));
  EXPECT_THAT(matrix_to_quaternion(R), AllCloseTo(q, 1e-12));
}

TEST(Rotation6D, RoundTripAndGramSchmidt) {
  torch::manual_seed(7);
  auto R = axis_angle_to_matrix(torch::randn({100, 3}, kD));
  auto r6 = matrix_to_rotation_6d(R);
  EXPECT_THAT(r6.select(-1, 0), AllCloseTo(R.select(-1, 0).select(-1, 0), 0.0));  // first column first
  EXPECT_THAT(rotation_6d_to_matrix(r6), AllCloseTo(R, 1e-12));
  auto any = torch::randn({100, 6}, kD);
  auto Rn = rotation_6d_to_matrix(any);
  EXPECT_THAT(Rn, IsRotation(1e-12));
  // The first column is the normalised first 3-vector.
  EXPECT_THAT(Rn.select(-1, 0), AllCloseTo(any.slice(-1, 0, 3) / any.slice(-1, 0, 3).norm(2, -1, true), 1e-14));
}

TEST(Rotation, LeadingDimsDtypeAndErrors) {
  auto aa = torch::randn({2, 5, 3}, torch::kFloat);
  auto R = axis_angle_to_matrix(aa);
  EXPECT_EQ(R.sizes(), (std::vector<int64_t>{2, 5, 3, 3}));
  EXPECT_EQ(R.dtype(), torch::kFloat);
  EXPECT_EQ(matrix_to_quaternion(R).sizes(), (std::vector<int64_t>{2, 5, 4}));
  EXPECT_EQ(matrix_to_rotation_6d(R).sizes(), (std::vector<int64_t>{2, 5, 6}));
  EXPECT_THAT(svd_orthogonalize(R), IsRotation(1e-5));
  EXPECT_THROW(axis_angle_to_matrix(torch::zeros({4, 4})), Error);
  EXPECT_THROW(matrix_to_axis_angle(torch::zeros({4, 3})), Error);
  EXPECT_THROW(quaternion_to_matrix(torch::zeros({3})), Error);
  EXPECT_THROW(axis_angle_to_matrix(torch::zeros({4, 3}, torch::kLong)), Error);
}

TEST(Rotation, MatchesCpu_CUDA) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device in this LibTorch build / machine";
  torch::manual_seed(11);
  auto aa = torch::randn({512, 3}, torch::kFloat);
  auto dev = torch::Device(torch::kCUDA);
  auto Rc = axis_angle_to_matrix(aa.to(dev));
  EXPECT_TRUE(Rc.is_cuda());
  EXPECT_THAT(Rc.cpu(), AllCloseTo(axis_angle_to_matrix(aa), 1e-5));
  EXPECT_THAT(matrix_to_axis_angle(Rc).cpu(), AllCloseTo(matrix_to_axis_angle(axis_angle_to_matrix(aa)), 1e-4));
  auto M = torch::randn({512, 3, 3}, torch::kFloat);
  auto Mc = M.to(dev).set_requires_grad(true);
  auto Rs = svd_orthogonalize(Mc);
  EXPECT_THAT(Rs.cpu(), AllCloseTo(svd_orthogonalize(M), 1e-4));
  Rs.sum().backward();
  EXPECT_TRUE(torch::isfinite(Mc.grad()).all().item<bool>());
  auto d = geodesic_distance(Rc, Rs.detach());
  EXPECT_THAT(d.cpu(), AllCloseTo(geodesic_distance(axis_angle_to_matrix(aa), svd_orthogonalize(M)), 1e-4));
}

TEST(RotationMidpoint, EqualsTheChordalMeanBySvd) {
  torch::manual_seed(9);
  auto R1 = axis_angle_to_matrix(torch::randn({500, 3}, kD) * 1.2);
  // Second rotations up to ~170 degrees away (the mean is unique below 180).
  auto axis = torch::randn({500, 3}, kD);
  axis = axis / axis.norm(2, -1, true);
  auto angle = torch::rand({500, 1}, kD) * 2.95;
  auto R2 = torch::matmul(axis_angle_to_matrix(axis * angle), R1);
  auto mid = rotation_midpoint(R1, R2);
  EXPECT_THAT(mid, IsRotation(1e-9));
  EXPECT_THAT(mid, AllCloseTo(svd_orthogonalize(R1 + R2), 1e-7));
  // Halfway: the same angle to both.
  EXPECT_THAT(geodesic_distance(mid, R1), AllCloseTo(geodesic_distance(mid, R2), 1e-7));
  EXPECT_THAT(rotation_midpoint(R1, R1), AllCloseTo(R1, 1e-12));
  EXPECT_THROW(rotation_midpoint(R1, R2.slice(0, 0, 3)), Error);
}

}  // namespace
}  // namespace skelformer
