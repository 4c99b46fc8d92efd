// Tests of the keypoint-consistent pose refinement (pose_refine.h) on the default body: convergence onto exact
// keypoints from a perturbed pose, the prior's hold, the joints and frames it leaves alone, the noise estimate
// behind the adaptive prior, and input errors.
#include "skelformer/fit/pose_refine.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "skelformer/core/check.h"
#include "skelformer/fit/fit_test_support.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

using fit_test::keypoints_of;
using fit_test::sequence;
using fit_test::subset;

// The body joints (0..21) turned by random rotations of about `angle` radians each.
at::Tensor perturbed(const at::Tensor& R, double angle) {
  auto P = R.clone();
  auto off = axis_angle_to_matrix(torch::randn({R.size(0), 22, 3}) * (angle / std::sqrt(3.0)));
  P.slice(1, 0, 22).copy_(torch::matmul(off, R.slice(1, 0, 22)));
  return P;
}

PoseRefineOptions fixed_prior(double prior, int iterations) {
  PoseRefineOptions o;
  o.adaptive_prior = false;
  o.prior = prior;
  o.iterations = iterations;
  return o;
}

TEST(RefinePose, ConvergesOntoExactKeypointsFromAPerturbedPose) {
  auto s = sequence(6, 1);
  auto w = torch::ones({6, 65});
  auto residual = [&](const at::Tensor& R, const at::Tensor& t) {
    return (keypoints_of(R, s.betas, t) - s.keypoints).norm(2, -1).max().item<double>();
  };
  // With the exact Jacobian, one Gauss-Newton step from a small error leaves only the second-order part.
  auto near = perturbed(s.rotations, 0.01);
  auto one = refine_pose(subset(), near, s.betas, s.keypoints, w, fixed_prior(1e-7, 1));
  EXPECT_LT(residual(one.rotations, one.trans), 0.1 * residual(near, s.trans));
  // From ~11 degrees per body joint, Levenberg-Marquardt with almost no prior gets within millimetres.
  auto start = perturbed(s.rotations, 0.2);
  auto r = refine_pose(subset(), start, s.betas, s.keypoints, w, fixed_prior(1e-7, 15));
  const double before = residual(start, s.trans);
  EXPECT_GT(before, 0.05);
  EXPECT_LT(residual(r.rotations, r.trans), 5e-3) << "before: " << before;
  // The keypoints it returns are those of its answer.
  ASSERT_EQ(r.keypoints.sizes(), s.keypoints.sizes());
  EXPECT_LT((r.keypoints - keypoints_of(r.rotations, s.betas, r.trans)).abs().max().item<double>(), 1e-4);
  // The observed part of the pose comes back: the mean rotation error of the body joints falls. (What the
  // keypoints do not observe, e.g. the split of a twist between two joints, stays where it started.)
  auto err = [&](const at::Tensor& R) {
    return geodesic_distance(R.slice(1, 0, 22), s.rotations.slice(1, 0, 22)).mean().item<double>();
  };
  EXPECT_LT(err(r.rotations), 0.6 * err(start)) << err(r.rotations) << " vs " << err(start);
  EXPECT_LT((r.trans - s.trans).norm(2, -1).max().item<double>(), 0.02);
  // The fingers are not refined by default: exactly as given.
  EXPECT_TRUE(torch::equal(r.rotations.slice(1, 22), start.slice(1, 22)));
}

TEST(RefinePose, ThePriorHoldsTheRotationsAndSparseFramesKeepTheirs) {
  auto s = sequence(4, 2);
  auto start = perturbed(s.rotations, 0.2);
  auto w = torch::ones({4, 65});
  w[1].zero_();
  w[1].slice(0, 0, 5).fill_(1);  // fewer than min_keypoints (6)
  auto held = refine_pose(subset(), start, s.betas, s.keypoints, w, fixed_prior(1e4, 2));
  EXPECT_LT(geodesic_distance(held.rotations, start).max().item<double>(), 2e-3);
  auto loose = refine_pose(subset(), start, s.betas, s.keypoints, w, fixed_prior(1e-4, 2));
  EXPECT_TRUE(torch::equal(loose.rotations[1], start[1]));
  EXPECT_GT(geodesic_distance(loose.rotations[0], start[0]).max().item<double>(), 0.05);
  // With joints = 52 the fingers move too.
  auto o = fixed_prior(1e-4, 2);
  o.joints = 52;
  auto hands = refine_pose(subset(), start, s.betas, s.keypoints, w, o);
  EXPECT_FALSE(torch::equal(hands.rotations[0].slice(0, 22), start[0].slice(0, 22)));
}

TEST(RefinePose, TheAdaptivePriorFollowsTheKeypointNoise) {
  auto s = sequence(32, 3);
  auto w = torch::ones({32, 65});
  PoseRefineOptions o;
  std::vector<double> noise, prior;
  for (double sigma : {0.005, 0.02, 0.04}) {
    auto noisy = s.keypoints + sigma * torch::randn_like(s.keypoints);
    auto r = refine_pose(subset(), s.rotations, s.betas, noisy, w, o);
    // The fit absorbs part of the noise, so the residual's sigma is an underestimate, by about 15 %.
    EXPECT_GT(r.noise_m, 0.6 * sigma) << sigma;
    EXPECT_LT(r.noise_m, 1.05 * sigma) << sigma;
    noise.push_back(r.noise_m);
    prior.push_back(r.prior);
  }
  EXPECT_LT(prior[0], prior[1]);
  EXPECT_LT(prior[1], prior[2]);
  // Fixed prior: no estimate.
  auto r = refine_pose(subset(), s.rotations, s.betas, s.keypoints, w, fixed_prior(0.05, 1));
  EXPECT_EQ(r.noise_m, -1);
  EXPECT_EQ(r.prior, 0.05);
}

TEST(RefinePose, BadInputIsAnError) {
  auto s = sequence(2, 4);
  auto w = torch::ones({2, 65});
  EXPECT_THROW(refine_pose(subset(), s.rotations, s.betas, s.keypoints, w, fixed_prior(0, 2)), Error);
  auto o = fixed_prior(0.01, 2);
  o.joints = 53;
  EXPECT_THROW(refine_pose(subset(), s.rotations, s.betas, s.keypoints, w, o), Error);
  EXPECT_THROW(refine_pose(subset(), s.rotations, s.betas, s.keypoints, torch::ones({3, 65}), PoseRefineOptions{}),
               Error);
  EXPECT_THROW(refine_pose(subset(), s.rotations, s.betas, s.keypoints.slice(1, 0, 17), w.slice(1, 0, 17),
                           PoseRefineOptions{}),
               Error);
  auto empty = refine_pose(subset(), s.rotations.slice(0, 0, 0), s.betas, s.keypoints.slice(0, 0, 0),
                           w.slice(0, 0, 0), PoseRefineOptions{});
  EXPECT_EQ(empty.rotations.size(0), 0);
}

}  // namespace
}  // namespace skelformer
