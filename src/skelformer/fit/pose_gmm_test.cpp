// Tests of the Gaussian-mixture pose prior (pose_gmm.h): the density against the closed form, EM recovering a
// planted mixture, the joint-limit penalty, the file round trip and malformed files.
#include "skelformer/fit/pose_gmm.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>

#include "skelformer/core/check.h"
#include "skelformer/core/npy.h"
#include "skelformer/core/tensor_npy.h"

namespace skelformer {
namespace {

// A one-joint (3-D) mixture with the given components.
PoseGmm small_gmm(const at::Tensor& weights, const at::Tensor& means, const at::Tensor& cov) {
  PoseGmm g;
  g.first_joint = 1;
  g.num_joints = 1;
  g.weights = weights, g.means = means, g.covariances = cov;
  g.lower = -torch::ones({3}), g.upper = torch::ones({3});
  g.prepare("test");
  return g;
}

TEST(PoseGmm, NllMatchesTheClosedFormGaussian) {
  auto A = torch::tensor({{0.3, 0.1, 0.0}, {0.0, 0.2, 0.05}, {0.1, 0.0, 0.4}}, torch::kDouble);
  auto cov = torch::matmul(A, A.t()) + 0.01 * torch::eye(3, torch::kDouble);
  auto mu = torch::tensor({0.1, -0.2, 0.3}, torch::kDouble);
  auto g = small_gmm(torch::ones({1}), mu.unsqueeze(0), cov.unsqueeze(0));
  auto x = torch::randn({5, 3}, torch::kDouble);
  auto d = x - mu;
  auto maha = (torch::matmul(d, torch::linalg_inv(cov)) * d).sum(1);
  auto expected = 0.5 * maha + 0.5 * std::log(torch::det(cov).item<double>()) + 1.5 * std::log(2 * M_PI);
  EXPECT_LT((g.nll(x) - expected).abs().max().item<double>(), 1e-9);
  // Two equal components at the same place give the same density as one.
  auto g2 = small_gmm(torch::ones({2}), mu.unsqueeze(0).repeat({2, 1}), cov.unsqueeze(0).repeat({2, 1, 1}));
  EXPECT_LT((g2.nll(x) - expected).abs().max().item<double>(), 1e-9);
}

TEST(PoseGmm, GradientPointsTowardsTheMean) {
  auto g = small_gmm(torch::ones({1}), torch::zeros({1, 3}), 0.1 * torch::eye(3).unsqueeze(0));
  auto x = torch::tensor({{0.5, -0.3, 0.2}}).requires_grad_(true);
  g.nll(x).sum().backward();
  // d/dx of 0.5 x^T (0.1 I)^-1 x = 10 x.
  EXPECT_LT((x.grad() - 10 * x.detach()).abs().max().item<double>(), 1e-4);
}

TEST(PoseGmm, EmRecoversAPlantedMixture) {
  torch::manual_seed(3);
  const int64_t n = 6000;
  auto a = torch::randn({n * 3 / 4, 6}, torch::kDouble) * 0.1 + 1.0;
  auto b = torch::randn({n / 4, 6}, torch::kDouble) * 0.2 - 1.0;
  GmmFitOptions o;
  o.components = 2;
  o.iterations = 50;
  auto g = fit_pose_gmm(torch::cat({a, b}), o);
  ASSERT_EQ(g.num_joints, 2);
  const int64_t big = g.weights[0].item<double>() > g.weights[1].item<double>() ? 0 : 1;
  EXPECT_NEAR(g.weights[big].item<double>(), 0.75, 0.02);
  EXPECT_LT((g.means[big] - 1.0).abs().max().item<double>(), 0.02);
  EXPECT_LT((g.means[1 - big] + 1.0).abs().max().item<double>(), 0.03);
  EXPECT_NEAR(g.covariances[big].diagonal().mean().item<double>(), 0.01, 0.002);
  EXPECT_NEAR(g.covariances[1 - big].diagonal().mean().item<double>(), 0.04, 0.006);
  // The limits are the data's extreme quantiles.
  EXPECT_LT(g.lower.max().item<double>(), -1.3);
  EXPECT_GT(g.upper.min().item<double>(), 1.2);
  // The planted mixture scores better than a wrong one.
  EXPECT_GT(mean_log_likelihood(g, a), mean_log_likelihood(g, -a));
}

TEST(PoseGmm, LimitPenaltyIsZeroInsideAndGrowsOutside) {
  auto g = small_gmm(torch::ones({1}), torch::zeros({1, 3}), torch::eye(3).unsqueeze(0));
  auto x = torch::tensor({{0.5, -0.9, 0.0}, {1.5, 0.0, -3.0}});
  auto p = g.limit_penalty(x);
  EXPECT_EQ(p[0].item<float>(), 0.0f);
  EXPECT_NEAR(p[1].item<float>(), 0.25f + 4.0f, 1e-5);
}

TEST(PoseGmm, FileRoundTripAndMalformedFiles) {
  auto dir = std::filesystem::temp_directory_path() / "skelformer_pose_gmm_test";
  std::filesystem::create_directories(dir);
  auto g = small_gmm(torch::tensor({0.3, 0.7}), torch::randn({2, 3}), 0.2 * torch::eye(3).unsqueeze(0).repeat({2, 1, 1}));
  g.sources = {"aist-smpl", "cmu"};
  const std::string path = (dir / "prior.npz").string();
  write_pose_gmm(path, g);
  auto r = read_pose_gmm(path);
  auto x = torch::randn({4, 3});
  EXPECT_LT((r.nll(x) - g.nll(x)).abs().max().item<double>(), 1e-4);
  EXPECT_EQ(r.sources, g.sources);
  // Not positive definite, wrong shape, missing field: errors that name the file and the field.
  auto z = read_npz(path);
  auto bad = z;
  bad["covariances"] = tensor_to_npy(-torch::eye(3).unsqueeze(0).repeat({2, 1, 1}));
  write_npz(path, bad);
  try {
    read_pose_gmm(path);
    FAIL() << "a negative covariance was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("covariances"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  bad = z;
  bad["means"] = tensor_to_npy(torch::zeros({2, 4}));
  write_npz(path, bad);
  EXPECT_THROW(read_pose_gmm(path), Error);
  bad = z;
  bad.erase("weights");
  write_npz(path, bad);
  EXPECT_THROW(read_pose_gmm(path), Error);
  EXPECT_THROW(read_pose_gmm((dir / "missing.npz").string()), Error);
  EXPECT_THROW(fit_pose_gmm(torch::randn({10, 6}), GmmFitOptions{}), Error);  // too few samples for 8 components
}

}  // namespace
}  // namespace skelformer
