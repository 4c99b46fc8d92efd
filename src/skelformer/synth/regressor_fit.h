// A keypoint regressor learned from answers (paper Sec. 3.3): each keypoint k is a convex combination of the
// mesh vertices, W_k = softmax(phi_k / T) over the V vertices, so that every row is non-negative and sums to 1
// without a penalty, and the temperature T sets how many vertices share a keypoint. phi is fitted by L-BFGS to
// pairs (posed vertices, target keypoints), e.g. a detector's triangulated keypoints on rendered bodies
// (skelformer regressor fit), minimising the weighted mean squared distance of W V_n from the targets. Targets
// farther than `outlier_m` from the initial regressor's keypoint are gross detection or triangulation errors
// (a swapped side, a hand found on the wrong arm) and are left out (gate_targets).
//
//   vertices [N, V, 3] float (metres)    targets [N, K, 3] (metres; any value where weight is 0)
//   weight   [N, K] >= 0 (0 = missing)   init [K, V] rows summing to 1 (the start, e.g. the anatomical regressor)
//   -> matrix [K, V] float, rows summing to 1
#pragma once

#include <ATen/Tensor.h>

#include <cstdint>
#include <vector>

namespace skelformer {

struct RegressorFitOptions {
  double temperature = 10.0;  // T of softmax(phi / T)
  int iterations = 200;       // L-BFGS iterations (function evaluations are bounded by 1.25x this)
  double init_floor = 1e-6;   // init weights below this start at this weight (log of 0 is not a start)
  double prune = 1e-3;        // final weights below this are set to 0 and the rows renormalised: a softmax row is
                              // dense (every vertex gets a little), while the compact skinning of the fits and
                              // the training loss (fit/body_subset.h) cost in proportion to the vertices used
  double outlier_m = 0.15;    // targets farther than this from the initial regressor's keypoint are left out
                              // (0 = keep every target)
  bool progress = true;       // a progress line on stderr
  void validate() const;
};

struct RegressorFit {
  at::Tensor matrix;                  // [K, V] float, rows sum to 1
  std::vector<double> rms_before_m;   // [K] root mean square distance to the kept targets with `init`
  std::vector<double> rms_after_m;    // [K] ... with the fitted matrix
  std::vector<double> median_before_m, median_after_m;  // [K] median distance to the kept targets
  std::vector<double> outlier_share;  // [K] share of the weighted targets left out by the gate
  std::vector<double> vertices_used;  // [K] effective number of vertices, exp(entropy of the row)
  int64_t nonzeros = 0;               // weights kept after pruning, all rows
  int64_t samples = 0;                // N
  double loss_before = 0, loss_after = 0;  // weighted mean squared distance (m^2)
};

/// Fits the regressor. A keypoint without any weighted target (one the detector never gives) keeps its `init`
/// row (renormalised) and NaN residuals. Throws Error for bad shapes, negative or non-finite weights, non-finite
/// targets where the weight is > 0, or no weighted target at all.
RegressorFit fit_keypoint_regressor(const at::Tensor& vertices, const at::Tensor& targets, const at::Tensor& weight,
                                    const at::Tensor& init, const RegressorFitOptions& options = {});

/// weight [N, K] with 0 where the target is farther than outlier_m from `reference` [K, V] applied to the vertices
/// (outlier_m <= 0: weight unchanged).
at::Tensor gate_targets(const at::Tensor& reference, const at::Tensor& vertices, const at::Tensor& targets,
                        const at::Tensor& weight, double outlier_m);

/// Per keypoint median distance (m) of `matrix` [K, V] applied to vertices [N, V, 3] from targets [N, K, 3]
/// over weight [N, K] > 0 (NaN for a keypoint without targets): the held-out residual.
std::vector<double> regressor_residuals(const at::Tensor& matrix, const at::Tensor& vertices,
                                        const at::Tensor& targets, const at::Tensor& weight);

/// Per keypoint, the row of `learned` or of `reference` (both [K, V]) that lies closer to the targets of a
/// validation split (median distance over weight > 0; vertices [N, V, 3], targets [N, K, 3]): a learned row is
/// kept only where it beats the reference by more than `margin_m` on bodies the fit did not see. A keypoint
/// without validation targets keeps the reference row.
struct RowChoice {
  at::Tensor matrix;                          // [K, V] the chosen rows
  std::vector<bool> learned;                  // [K] true: the learned row
  std::vector<double> reference_m, learned_m;  // [K] the validation medians of both (NaN: no target)
};
RowChoice choose_rows(const at::Tensor& learned, const at::Tensor& reference, const at::Tensor& vertices,
                      const at::Tensor& targets, const at::Tensor& weight, double margin_m = 0.0);

}  // namespace skelformer
