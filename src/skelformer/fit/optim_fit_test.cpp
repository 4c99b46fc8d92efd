// Tests of the optimisation fit (optim_fit.h) on the default body: convergence from the mean pose onto exact
// keypoints, the temporal term against noise, the anchor's hold on a good start, and input errors.
#include "skelformer/fit/optim_fit.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "skelformer/core/check.h"
#include "skelformer/fit/fit_test_support.h"
#include "skelformer/fit/sequence_fit.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

using fit_test::keypoints_of;
using fit_test::sequence;
using fit_test::subset;

// A broad prior: one Gaussian at the rest pose, 0.5 rad per value, limits at +-pi.
const PoseGmm& broad_prior() {
  static const PoseGmm g = [] {
    PoseGmm p;
    p.weights = torch::ones({1});
    p.means = torch::zeros({1, 63});
    p.covariances = 0.25 * torch::eye(63).unsqueeze(0);
    p.lower = -M_PI * torch::ones({63}), p.upper = M_PI * torch::ones({63});
    p.prepare("test prior");
    return p;
  }();
  return g;
}

double body_rotation_error(const at::Tensor& R, const at::Tensor& truth) {
  return geodesic_distance(R.slice(1, 1, 22), truth.slice(1, 1, 22)).mean().item<double>();
}

TEST(OptimFit, ConvergesOntoExactKeypointsFromANearbyStart) {
  auto s = sequence(8, 2);
  auto w = torch::ones({8, 65});
  torch::manual_seed(4);
  auto start = s.rotations.clone();
  start.slice(1, 0, 22).copy_(torch::matmul(axis_angle_to_matrix(torch::randn({8, 22, 3}) * 0.06), s.rotations.slice(1, 0, 22)));
  OptimFitOptions o;
  o.sigma_m = 0.002;
  o.iterations = 60;
  o.fit_shape = false;
  auto residual_of = [&](const at::Tensor& R, const at::Tensor& b, const at::Tensor& t) {
    return (keypoints_of(R, b, t) - s.keypoints).norm(2, -1).mean().item<double>();
  };
  auto f = fit_body_optim(subset(), broad_prior(), start, s.betas, s.trans, s.keypoints, w, o);
  const double before = residual_of(start, s.betas, s.trans), after = residual_of(f.rotations, f.betas, f.trans);
  EXPECT_GT(before, 0.03);
  EXPECT_LT(after, 0.003) << "before " << before;
  // What the keypoints observe comes back (the twist of a straight limb, say, they do not).
  EXPECT_LT(body_rotation_error(f.rotations, s.rotations), 0.8 * body_rotation_error(start, s.rotations));
  // The keypoints it returns are its answer's; the energy fell.
  EXPECT_LT((f.keypoints - keypoints_of(f.rotations, f.betas, f.trans)).abs().max().item<double>(), 2e-3);
  EXPECT_LT(f.energy_end, f.energy_start);
  // With the shape refits, from zero betas: the shape moves towards the truth where the keypoints see it (the
  // rest body's keypoints; the last betas barely move them).
  o.fit_shape = true;
  auto g = fit_body_optim(subset(), broad_prior(), start, torch::zeros({16}), s.trans, s.keypoints, w, o);
  auto rest = torch::eye(3).expand({1, 52, 3, 3});
  auto shape_error = [&](const at::Tensor& b) {
    return (keypoints_of(rest, b, torch::zeros({1, 3})) - keypoints_of(rest, s.betas, torch::zeros({1, 3})))
        .norm(2, -1).mean().item<double>();
  };
  EXPECT_LT(shape_error(g.betas), 0.75 * shape_error(torch::zeros({16})));
  EXPECT_LT(residual_of(g.rotations, g.betas, g.trans), 0.015);
}

TEST(OptimFit, ImprovesOnTheRestPose) {
  auto s = sequence(8, 2);
  auto w = torch::ones({8, 65});
  auto start = torch::eye(3).expand({8, 52, 3, 3}).contiguous();
  RootFitOptions rf;
  auto root = fit_root(subset(), start, torch::zeros({16}), s.keypoints, w, rf);
  start.select(1, 0).copy_(root.root);
  OptimFitOptions o;
  o.sigma_m = 0.005;
  auto f = fit_body_optim(subset(), broad_prior(), start, torch::zeros({16}), root.trans, s.keypoints, w, o);
  const double residual = (keypoints_of(f.rotations, f.betas, f.trans) - s.keypoints).norm(2, -1).mean().item<double>();
  const double before = (keypoints_of(start, torch::zeros({16}), root.trans) - s.keypoints).norm(2, -1).mean().item<double>();
  // From the rest pose an optimiser can stop in a local minimum (what the paper holds against it), but it
  // must get most of the way: these poses turn every joint at random.
  EXPECT_GT(before, 0.2);
  EXPECT_LT(residual, 0.15 * before) << "before " << before;
  EXPECT_LT(body_rotation_error(f.rotations, s.rotations), body_rotation_error(start, s.rotations));
}

// A smooth motion: every body joint turns from one random pose to another over F frames.
fit_test::Sequence smooth_sequence(int64_t F) {
  auto a = fit_test::sequence(2, 5);
  auto aa = matrix_to_axis_angle(a.rotations);  // [2, 52, 3]
  auto u = torch::linspace(0, 1, F).view({F, 1, 1});
  fit_test::Sequence s;
  s.rotations = axis_angle_to_matrix(aa[0] * (1 - u) + aa[1] * u);
  s.betas = a.betas;
  s.trans = torch::linspace(0, 1, F).unsqueeze(1) * torch::tensor({{0.5, 0.0, 0.2}});
  s.keypoints = keypoints_of(s.rotations, s.betas, s.trans);
  return s;
}

TEST(OptimFit, TemporalTermReducesTheErrorUnderNoise) {
  const int64_t F = 30;
  auto s = smooth_sequence(F);
  torch::manual_seed(7);
  auto noisy = s.keypoints + 0.03 * torch::randn_like(s.keypoints);
  auto w = torch::ones({F, 65});
  OptimFitOptions o;
  o.sigma_m = 0.03;
  o.stages = {1.0};
  o.fit_shape = false;
  auto joint_error = [&](const OptimFit& f) {
    auto J = subset().forward(f.rotations, f.betas.expand({F, 16})).joints + f.trans.unsqueeze(1);
    auto G = subset().forward(s.rotations, s.betas.expand({F, 16})).joints + s.trans.unsqueeze(1);
    return (J - G).norm(2, -1).mean().item<double>();
  };
  auto single = fit_body_optim(subset(), broad_prior(), s.rotations, s.betas, s.trans, noisy, w, o);
  o.temporal = true;
  o.accel_sigma = 2.0;  // m/s^2: the motion is slow
  auto smooth = fit_body_optim(subset(), broad_prior(), s.rotations, s.betas, s.trans, noisy, w, o);
  EXPECT_LT(joint_error(smooth), 0.75 * joint_error(single)) << joint_error(smooth) << " vs " << joint_error(single);
}

TEST(OptimFit, AnchorHoldsAGoodStart) {
  auto s = sequence(6, 4);
  torch::manual_seed(9);
  auto noisy = s.keypoints + 0.03 * torch::randn_like(s.keypoints);
  auto w = torch::ones({6, 65});
  OptimFitOptions o;
  o.sigma_m = 0.03;
  o.stages = {1.0};
  o.fit_shape = false;
  auto free = fit_body_optim(subset(), broad_prior(), s.rotations, s.betas, s.trans, noisy, w, o);
  o.anchor_sigma_rad = 0.02;
  auto held = fit_body_optim(subset(), broad_prior(), s.rotations, s.betas, s.trans, noisy, w, o);
  EXPECT_LT(body_rotation_error(held.rotations, s.rotations), 0.5 * body_rotation_error(free.rotations, s.rotations));
}

TEST(OptimFit, RejectsBadInput) {
  auto s = sequence(2, 1);
  auto w = torch::ones({2, 65});
  OptimFitOptions o;
  EXPECT_THROW(fit_body_optim(subset(), broad_prior(), s.rotations, s.betas, s.trans, s.keypoints, torch::ones({2, 64}), o),
               Error);
  EXPECT_THROW(fit_body_optim(subset(), broad_prior(), s.rotations.slice(1, 0, 24), s.betas, s.trans, s.keypoints, w, o),
               Error);
  auto nan_kp = s.keypoints.clone();
  nan_kp[0][0][0] = NAN;
  EXPECT_THROW(fit_body_optim(subset(), broad_prior(), s.rotations, s.betas, s.trans, nan_kp, w, o), Error);
  PoseGmm hands;  // a prior over other joints
  hands.first_joint = 22, hands.num_joints = 21;
  hands.weights = torch::ones({1}), hands.means = torch::zeros({1, 63});
  hands.covariances = torch::eye(63).unsqueeze(0), hands.lower = -torch::ones({63}), hands.upper = torch::ones({63});
  hands.prepare("hands prior");
  EXPECT_THROW(fit_body_optim(subset(), hands, s.rotations, s.betas, s.trans, s.keypoints, w, o), Error);
  o.stages = {};
  EXPECT_THROW(fit_body_optim(subset(), broad_prior(), s.rotations, s.betas, s.trans, s.keypoints, w, o), Error);
}

}  // namespace
}  // namespace skelformer
