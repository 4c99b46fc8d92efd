// The learned pose prior of the optimisation fits (`solve --solver optim`, optim_fit.h): a Gaussian mixture over
// the body joints' local rotations as axis-angles (joints 1-21, 63 values: SMPLify's parametrisation of a GMM
// pose prior), and per-value ranges from the same data that serve as joint limits. The project fits it itself
// (`skelformer data pose-prior`, EM below) on its own training poses; no third-party prior file is needed.
//
// File (npz): weights [C], means [C, D], covariances [C, D, D] (radians^2), lower / upper [D] (radians),
// first_joint, num_joints (scalars), sources (strings: the data it was fitted on). D = 3 * num_joints.
#pragma once

#include <ATen/Tensor.h>

#include <cstdint>
#include <string>
#include <vector>

namespace skelformer {

struct PoseGmm {
  at::Tensor weights;         // [C] mixture weights, sum 1
  at::Tensor means;           // [C, D]
  at::Tensor covariances;     // [C, D, D]
  at::Tensor lower, upper;    // [D] joint limits: quantiles of the fitted data
  int64_t first_joint = 1, num_joints = 21;
  std::vector<std::string> sources;

  int64_t dims() const { return 3 * num_joints; }
  /// Checks shapes, finiteness, positive weights and positive-definite covariances; prepares the factors used
  /// by nll(). `what` names the source in errors. Called by read_pose_gmm and fit_pose_gmm.
  void prepare(const std::string& what);

  /// Negative log-density -log sum_c w_c N(x; mu_c, Sigma_c): x [B, D] -> [B] (differentiable; float32/64 as x).
  at::Tensor nll(const at::Tensor& x) const;
  /// Joint-limit penalty sum_d relu(lower_d - x_d)^2 + relu(x_d - upper_d)^2 (radians^2): x [B, D] -> [B].
  at::Tensor limit_penalty(const at::Tensor& x) const;
  /// The body-joint axis-angles of local rotations [B, J, 3, 3] -> [B, D] (joints first_joint..).
  at::Tensor features(const at::Tensor& rotations) const;

 private:
  at::Tensor precision_chol_;  // [C, D, D] L with Sigma^-1 = L L^T (lower)
  at::Tensor log_norm_;        // [C] log w_c + log det L_c - D/2 log(2 pi)
};

struct GmmFitOptions {
  int components = 8;
  int iterations = 60;            // EM iterations at most
  double tolerance = 1e-5;        // stop when the mean log-likelihood gains less than this per iteration
  double regularization = 1e-4;   // added to every covariance's diagonal (radians^2)
  double limit_quantile = 0.001;  // lower / upper = this and 1 - this quantile per value
  uint64_t seed = 1;
  void validate() const;
};

/// EM on samples [N, D] (axis-angles, radians; N >= 10 * components) with k-means++ style seeding; logs the
/// mean log-likelihood per iteration. Throws Error on bad shapes or non-finite samples.
PoseGmm fit_pose_gmm(const at::Tensor& samples, const GmmFitOptions& options, int64_t first_joint = 1);

/// Mean log-likelihood per sample of x [N, D] under the mixture (for reports and tests).
double mean_log_likelihood(const PoseGmm& gmm, const at::Tensor& x);

void write_pose_gmm(const std::string& path, const PoseGmm& gmm);
/// Reads and prepares a prior file; throws Error naming the file and the field on anything malformed.
PoseGmm read_pose_gmm(const std::string& path);

/// The shipped prior: $SKELFORMER_POSE_PRIOR when set, else <source_dir>/weights/pose_prior_gmm.npz.
std::string resolve_pose_prior_path(const std::string& given, const std::string& source_dir);

}  // namespace skelformer
