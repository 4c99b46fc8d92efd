// Tests of the closed-form fits after the network (sequence_fit.h) on the default body: the sequence shape from
// exact and corrupted keypoints, the prior's pull, the root rotation and translation, and input errors.
#include "skelformer/fit/sequence_fit.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "skelformer/core/check.h"
#include "skelformer/fit/fit_test_support.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

using fit_test::sequence;
using fit_test::subset;

double max_abs(const at::Tensor& a) { return a.abs().max().item<double>(); }

TEST(FitSequenceBetas, RecoversTheShapeFromExactKeypoints) {
  auto s = sequence(16, 1);  // enough poses that every shape component moves some keypoint
  auto w = torch::ones({16, 65});
  w.slice(1, 40, 50).zero_();
  s.keypoints.slice(1, 40, 50).fill_(1e3);  // unweighted keypoints carry any value
  ShapeFitOptions o;
  o.prior = 1e-7;
  auto b = fit_sequence_betas(subset(), s.rotations, s.keypoints, w, torch::zeros({16}), o);
  EXPECT_LT(max_abs(b - s.betas), 2e-2) << b;
  // Far from exact without the fit: the network's answer here would be the zero shape.
  EXPECT_GT(max_abs(s.betas), 0.5);
}

TEST(FitSequenceBetas, ReweightingResistsOutliers) {
  auto s = sequence(16, 2);
  auto noisy = s.keypoints + 0.005 * torch::randn_like(s.keypoints);
  noisy.select(1, 9).add_(torch::tensor({0.3f, -0.2f, 0.25f}));  // one keypoint far off in every frame
  ShapeFitOptions o;
  o.prior = 1e-6;
  o.reweightings = 0;
  auto plain = fit_sequence_betas(subset(), s.rotations, noisy, torch::ones({16, 65}), torch::zeros({16}), o);
  o.reweightings = 3;
  auto robust = fit_sequence_betas(subset(), s.rotations, noisy, torch::ones({16, 65}), torch::zeros({16}), o);
  const double e_plain = (plain - s.betas).norm().item<double>(), e_robust = (robust - s.betas).norm().item<double>();
  EXPECT_LT(e_robust, 0.5 * e_plain) << e_robust << " vs " << e_plain;
}

TEST(FitSequenceBetas, PriorPullsTowardsTheInitialShapeAndNoDataKeepsIt) {
  auto s = sequence(4, 3);
  auto init = torch::randn({16});
  ShapeFitOptions o;
  o.prior = 1e6;
  EXPECT_LT(max_abs(fit_sequence_betas(subset(), s.rotations, s.keypoints, torch::ones({4, 65}), init, o) - init),
            1e-3);
  o.prior = 1e-3;
  EXPECT_TRUE(torch::equal(fit_sequence_betas(subset(), s.rotations, s.keypoints, torch::zeros({4, 65}), init, o),
                           init));
  o.prior = 0;
  EXPECT_THROW(fit_sequence_betas(subset(), s.rotations, s.keypoints, torch::ones({4, 65}), init, o), Error);
  EXPECT_THROW(fit_sequence_betas(subset(), s.rotations, s.keypoints, torch::ones({3, 65}), init, ShapeFitOptions{}),
               Error);
}

TEST(FitRoot, RecoversATurnedRootAndTheTranslation) {
  auto s = sequence(6, 4);
  // The network's root is off by up to ~10 degrees; the fit turns it back onto the keypoints.
  auto off = axis_angle_to_matrix(torch::randn({6, 3}) * 0.1);
  auto R = s.rotations.clone();
  R.select(1, 0).copy_(torch::matmul(off, R.select(1, 0)));
  auto w = torch::ones({6, 65});
  RootFitOptions o;
  auto fit = fit_root(subset(), R, s.betas, s.keypoints, w, o);
  EXPECT_LT(geodesic_distance(fit.root, s.rotations.select(1, 0)).max().item<double>(), 1e-3);
  EXPECT_LT(max_abs(fit.trans - s.trans), 1e-3);
  // Translation only: the root stays as given.
  o.rotate = false;
  auto t_only = fit_root(subset(), R, s.betas, s.keypoints, w, o);
  EXPECT_TRUE(torch::equal(t_only.root, R.select(1, 0)));
  // A frame with fewer than min_keypoints weighted keypoints keeps its root.
  o.rotate = true;
  w[2].zero_();
  w[2].slice(0, 0, 4).fill_(1);
  auto sparse = fit_root(subset(), R, s.betas, s.keypoints, w, o);
  EXPECT_TRUE(torch::allclose(sparse.root[2], R.select(1, 0)[2]));
  EXPECT_LT(geodesic_distance(sparse.root[3], s.rotations[3][0]).item<double>(), 1e-3);
  EXPECT_THROW(fit_root(subset(), R, torch::zeros({16, 1}), s.keypoints, w, o), Error);
}

}  // namespace
}  // namespace skelformer
