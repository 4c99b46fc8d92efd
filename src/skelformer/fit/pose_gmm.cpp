#include "skelformer/fit/pose_gmm.h"

#include <torch/torch.h>

#include <cmath>
#include <cstdlib>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/log.h"
#include "skelformer/core/npy.h"
#include "skelformer/core/tensor_npy.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

constexpr double kLog2Pi = 1.8378770664093453;

// Per-component log N(x; mu_c, Sigma_c) + log w_c: x [B, D] -> [B, C].
at::Tensor component_log_density(const at::Tensor& x, const at::Tensor& means, const at::Tensor& chol,
                                 const at::Tensor& log_norm) {
  auto diff = x.unsqueeze(0) - means.unsqueeze(1);  // [C, B, D]
  auto y = torch::matmul(diff, chol);                // [C, B, D]: |y|^2 = diff^T Sigma^-1 diff
  return (log_norm.unsqueeze(1) - 0.5 * y.pow(2).sum(-1)).t();
}

// Sigma [C, D, D] -> (L with Sigma^-1 = L L^T, log det L) [C, D, D], [C]; throws when not positive definite.
std::pair<at::Tensor, at::Tensor> precision_factor(const at::Tensor& cov, const std::string& what) {
  auto [U, info] = torch::linalg_cholesky_ex(cov);
  SF_THROW_IF(info.ne(0).any().item<bool>(), "{}: covariances: every component must be positive definite", what);
  const int64_t D = cov.size(-1);
  auto eye = torch::eye(D, cov.options()).expand_as(cov);
  auto Uinv = torch::linalg_solve_triangular(U, eye, /*upper=*/false);  // U^-1
  return {Uinv.transpose(1, 2).contiguous(), -U.diagonal(0, 1, 2).log().sum(-1)};
}

}  // namespace

void GmmFitOptions::validate() const {
  SF_THROW_IF(components < 1, "pose prior: components must be >= 1, got {}", components);
  SF_THROW_IF(iterations < 1, "pose prior: iterations must be >= 1, got {}", iterations);
  SF_THROW_IF(!(regularization > 0), "pose prior: regularization must be > 0, got {}", regularization);
  SF_THROW_IF(!(limit_quantile >= 0 && limit_quantile < 0.5), "pose prior: limit_quantile must be in [0, 0.5)");
}

void PoseGmm::prepare(const std::string& what) {
  SF_THROW_IF(first_joint < 0 || num_joints < 1, "{}: first_joint / num_joints out of range ({}, {})", what,
              first_joint, num_joints);
  const int64_t D = dims();
  check_shape(weights, {"C"}, "weights", what, true);
  const int64_t C = weights.size(0);
  SF_THROW_IF(C < 1, "{}: weights: expected at least one component", what);
  check_shape(means, {Dim("C", C), Dim("D", D)}, "means", what, true);
  check_shape(covariances, {Dim("C", C), Dim("D", D), Dim("D", D)}, "covariances", what, true);
  check_shape(lower, {Dim("D", D)}, "lower", what, true);
  check_shape(upper, {Dim("D", D)}, "upper", what, true);
  SF_THROW_IF(!(weights > 0).all().item<bool>(), "{}: weights: every mixture weight must be > 0", what);
  SF_THROW_IF(!(upper >= lower).all().item<bool>(), "{}: upper must be >= lower for every value", what);
  weights = (weights / weights.sum()).to(torch::kDouble);
  means = means.to(torch::kDouble), covariances = covariances.to(torch::kDouble);
  lower = lower.to(torch::kDouble), upper = upper.to(torch::kDouble);
  auto [L, logdet] = precision_factor(covariances, what);
  precision_chol_ = L;
  log_norm_ = weights.log() + logdet - 0.5 * D * kLog2Pi;
}

at::Tensor PoseGmm::nll(const at::Tensor& x) const {
  SF_CHECK(precision_chol_.defined());
  check_shape(x, {"B", Dim("D", dims())}, "x", "PoseGmm::nll");
  const auto dt = x.scalar_type();
  auto lp = component_log_density(x, means.to(dt), precision_chol_.to(dt), log_norm_.to(dt));
  return -torch::logsumexp(lp, 1);
}

at::Tensor PoseGmm::limit_penalty(const at::Tensor& x) const {
  check_shape(x, {"B", Dim("D", dims())}, "x", "PoseGmm::limit_penalty");
  const auto dt = x.scalar_type();
  return (torch::relu(lower.to(dt) - x).pow(2) + torch::relu(x - upper.to(dt)).pow(2)).sum(1);
}

at::Tensor PoseGmm::features(const at::Tensor& rotations) const {
  SF_THROW_IF(rotations.dim() != 4 || rotations.size(1) < first_joint + num_joints,
              "PoseGmm: rotations must be [B, >= {}, 3, 3], got {}", first_joint + num_joints,
              shape_string(rotations.sizes()));
  return matrix_to_axis_angle(rotations.slice(1, first_joint, first_joint + num_joints))
      .reshape({rotations.size(0), dims()});
}

double mean_log_likelihood(const PoseGmm& gmm, const at::Tensor& x) {
  torch::NoGradGuard ng;
  double s = 0;
  for (int64_t i = 0; i < x.size(0); i += 65536)
    s -= gmm.nll(x.slice(0, i, std::min(x.size(0), i + 65536)).to(torch::kDouble)).sum().item<double>();
  return s / std::max<int64_t>(1, x.size(0));
}

PoseGmm fit_pose_gmm(const at::Tensor& samples, const GmmFitOptions& opt, int64_t first_joint) {
  opt.validate();
  torch::NoGradGuard ng;
  check_shape(samples, {"N", "D"}, "samples", "fit_pose_gmm", true);
  const int64_t N = samples.size(0), D = samples.size(1), C = opt.components;
  SF_THROW_IF(D % 3 != 0, "fit_pose_gmm: samples must hold 3 values per joint, got D = {}", D);
  SF_THROW_IF(N < 10 * C, "fit_pose_gmm: {} samples are too few for {} components (need >= {})", N, C, 10 * C);
  auto X = samples.to(torch::kDouble).contiguous();
  auto gen = at::make_generator<at::CPUGeneratorImpl>(opt.seed);
  // k-means++ seeding, then hard assignments to the nearest seed for the first covariances.
  auto means = torch::empty({C, D}, X.options());
  means[0] = X[torch::randint(N, {1}, gen, torch::kLong).item<int64_t>()];
  auto d2 = (X - means[0]).pow(2).sum(1);
  for (int64_t c = 1; c < C; ++c) {
    means[c] = X[torch::multinomial(d2 / d2.sum(), 1, false, gen).item<int64_t>()];
    d2 = torch::minimum(d2, (X - means[c]).pow(2).sum(1));
  }
  auto resp = torch::nn::functional::one_hot(torch::cdist(X, means).argmin(1), C).to(torch::kDouble);  // [N, C]
  PoseGmm g;
  g.first_joint = first_joint;
  g.num_joints = D / 3;
  const auto eye = torch::eye(D, X.options());
  double last = -INFINITY;
  Progress progress("pose prior EM", opt.iterations, "iterations");
  for (int it = 0; it < opt.iterations; ++it) {
    // M-step.
    auto nk = resp.sum(0).clamp_min(1e-9);                         // [C]
    g.weights = nk / N;
    g.means = torch::matmul(resp.t(), X) / nk.unsqueeze(1);        // [C, D]
    auto diff = X.unsqueeze(0) - g.means.unsqueeze(1);             // [C, N, D]
    g.covariances = torch::matmul((diff * resp.t().unsqueeze(-1)).transpose(1, 2), diff) / nk.view({C, 1, 1}) +
                    opt.regularization * eye;
    auto [L, logdet] = precision_factor(g.covariances, "fit_pose_gmm");
    // E-step.
    auto lp = component_log_density(X, g.means, L, g.weights.log() + logdet - 0.5 * D * kLog2Pi);  // [N, C]
    auto norm = torch::logsumexp(lp, 1, true);
    resp = (lp - norm).exp();
    const double ll = norm.mean().item<double>();
    progress.advance(1, fmt::format("log-likelihood {:.3f}", ll));
    if (ll - last < opt.tolerance) break;
    last = ll;
  }
  progress.finish();
  auto sorted = std::get<0>(X.sort(0));
  const int64_t lo = static_cast<int64_t>(std::floor(opt.limit_quantile * (N - 1)));
  g.lower = sorted[lo].clone();
  g.upper = sorted[N - 1 - lo].clone();
  g.prepare("fit_pose_gmm");
  return g;
}

void write_pose_gmm(const std::string& path, const PoseGmm& g) {
  Npz z;
  z["weights"] = tensor_to_npy(g.weights.to(torch::kFloat));
  z["means"] = tensor_to_npy(g.means.to(torch::kFloat));
  z["covariances"] = tensor_to_npy(g.covariances.to(torch::kFloat));
  z["lower"] = tensor_to_npy(g.lower.to(torch::kFloat));
  z["upper"] = tensor_to_npy(g.upper.to(torch::kFloat));
  z["first_joint"] = NpyArray::from_ints({g.first_joint}, {});
  z["num_joints"] = NpyArray::from_ints({g.num_joints}, {});
  z["sources"] = NpyArray::from_strings(g.sources.empty() ? std::vector<std::string>{""} : g.sources);
  write_npz(path, z);
}

PoseGmm read_pose_gmm(const std::string& path) {
  SF_THROW_IF(!path_exists(path), "pose prior '{}' does not exist", path);
  auto z = read_npz(path);
  auto scalar = [&](const char* key) {
    auto v = npz_get(z, key, path, "an integer scalar").to_ints();
    SF_THROW_IF(v.size() != 1, "{}: '{}' must be one integer, got {} values", path, key, v.size());
    return v[0];
  };
  PoseGmm g;
  g.first_joint = scalar("first_joint");
  g.num_joints = scalar("num_joints");
  SF_THROW_IF(g.num_joints < 1 || g.num_joints > 64 || g.first_joint < 0 || g.first_joint > 64,
              "{}: first_joint / num_joints out of range ({}, {})", path, g.first_joint, g.num_joints);
  auto get = [&](const char* key, const char* expected) {
    return npy_to_tensor(npz_get(z, key, path, expected), path + ":" + key, at::kDouble);
  };
  g.weights = get("weights", "[C] mixture weights");
  g.means = get("means", "[C, D] means");
  g.covariances = get("covariances", "[C, D, D] covariances");
  g.lower = get("lower", "[D] lower limits");
  g.upper = get("upper", "[D] upper limits");
  if (z.count("sources")) g.sources = z.at("sources").to_strings();
  g.prepare(path);
  return g;
}

std::string resolve_pose_prior_path(const std::string& given, const std::string& source_dir) {
  if (!given.empty()) {
    SF_THROW_IF(!path_exists(given), "pose prior '{}' (--prior) does not exist", given);
    return given;
  }
  if (const char* env = std::getenv("SKELFORMER_POSE_PRIOR"); env && *env) {
    SF_THROW_IF(!path_exists(env), "pose prior '{}' ($SKELFORMER_POSE_PRIOR) does not exist", env);
    return env;
  }
  std::string p = source_dir + "/weights/pose_prior_gmm.npz";
  SF_THROW_IF(!path_exists(p), "no pose prior: give --prior FILE or set $SKELFORMER_POSE_PRIOR (the shipped "
              "file {} is missing; `skelformer data pose-prior` makes one)", p);
  return p;
}

}  // namespace skelformer
