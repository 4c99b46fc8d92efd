// Temperature-scaled softmax keypoint regressor fitted by L-BFGS; see regressor_fit.h.
#include "skelformer/synth/regressor_fit.h"

#include <torch/torch.h>

#include <cmath>

#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/core/tensor_npy.h"

namespace skelformer {
namespace {

// Per keypoint sum over samples of weight * squared distance, and the weight sums: [K], [K].
std::pair<at::Tensor, at::Tensor> weighted_sq(const at::Tensor& W, const at::Tensor& V, const at::Tensor& y,
                                              const at::Tensor& w) {
  auto pred = torch::einsum("kv,nvd->nkd", {W, V});  // [N, K, 3]
  auto sq = (pred - y).pow(2).sum(-1);               // [N, K]
  return {(sq * w).sum(0), w.sum(0)};
}

// Per keypoint median of the distances where w > 0 ([K], NaN where none).
std::vector<double> medians(const at::Tensor& W, const at::Tensor& V, const at::Tensor& y, const at::Tensor& w) {
  auto d = (torch::einsum("kv,nvd->nkd", {W, V}) - y).norm(2, -1);  // [N, K]
  std::vector<double> out;
  for (int64_t k = 0; k < d.size(1); ++k) {
    auto sel = d.select(1, k).masked_select(w.select(1, k) > 0);
    out.push_back(sel.numel() > 0 ? sel.median().item<double>() : NAN);
  }
  return out;
}

}  // namespace

at::Tensor gate_targets(const at::Tensor& reference, const at::Tensor& vertices, const at::Tensor& targets,
                        const at::Tensor& weight, double outlier_m) {
  torch::NoGradGuard ng;
  if (!(outlier_m > 0)) return weight;
  auto y = torch::where((weight > 0).unsqueeze(-1), targets.to(torch::kFloat), torch::zeros({}, torch::kFloat));
  auto d = (torch::einsum("kv,nvd->nkd", {reference.to(torch::kFloat), vertices.to(torch::kFloat)}) - y).norm(2, -1);
  return torch::where(d <= outlier_m, weight.to(torch::kFloat), torch::zeros({}, torch::kFloat));
}

void RegressorFitOptions::validate() const {
  SF_THROW_IF(!(temperature > 0), "regressor fit: temperature {} (expected > 0)", temperature);
  SF_THROW_IF(iterations < 1, "regressor fit: iterations {} (expected >= 1)", iterations);
  SF_THROW_IF(!(init_floor > 0 && init_floor < 1), "regressor fit: init_floor {} (expected in (0, 1))", init_floor);
  SF_THROW_IF(!(outlier_m >= 0), "regressor fit: outlier_m {} (expected >= 0)", outlier_m);
  SF_THROW_IF(!(prune >= 0 && prune < 0.5), "regressor fit: prune {} (expected in [0, 0.5))", prune);
}

RegressorFit fit_keypoint_regressor(const at::Tensor& vertices, const at::Tensor& targets, const at::Tensor& weight,
                                    const at::Tensor& init, const RegressorFitOptions& o) {
  o.validate();
  check_shape(vertices, {"N", "V", 3}, "vertices", "regressor fit", /*finite=*/true);
  check_shape(targets, {vertices.size(0), "K", 3}, "targets", "regressor fit");
  check_shape(weight, {vertices.size(0), targets.size(1)}, "weight", "regressor fit");
  check_shape(init, {targets.size(1), vertices.size(1)}, "init", "regressor fit", /*finite=*/true);
  torch::NoGradGuard outer;
  const auto V = vertices.to(torch::kFloat).contiguous();
  auto w = weight.to(torch::kFloat);
  SF_THROW_IF(!torch::isfinite(w).all().item<bool>() || (w < 0).any().item<bool>(),
              "regressor fit: weights must be finite and >= 0");
  SF_THROW_IF(((w > 0).logical_and(torch::isfinite(targets).all(-1).logical_not())).any().item<bool>(),
              "regressor fit: a target with weight > 0 is not finite");
  auto y = torch::where((w > 0).unsqueeze(-1), targets.to(torch::kFloat), torch::zeros({}, torch::kFloat));
  RegressorFit fit;
  {
    auto gated = gate_targets(init, V, y, w, o.outlier_m);
    auto all = w.sum(0);
    auto share = torch::where(all > 0, 1 - gated.sum(0) / all.clamp_min(1e-30), torch::zeros({}, torch::kFloat))
                     .contiguous();
    fit.outlier_share.assign(share.data_ptr<float>(), share.data_ptr<float>() + share.numel());
    w = gated;
  }
  auto wsum = w.sum(0);
  SF_THROW_IF(!(wsum > 0).any().item<bool>(), "regressor fit: no keypoint has a weighted target");
  SF_THROW_IF((init < 0).any().item<bool>(), "regressor fit: the initial regressor has negative weights");

  fit.samples = V.size(0);
  const double T = o.temperature;
  // phi = T log(init), so that softmax(phi / T) starts at the (renormalised) initial regressor.
  auto phi = (T * init.to(torch::kFloat).clamp_min(o.init_floor).log()).detach().clone().requires_grad_(true);
  const double total_w = wsum.sum().item<double>();
  {
    auto [s, n] = weighted_sq(torch::softmax(phi.detach() / T, 1), V, y, w);
    fit.loss_before = s.sum().item<double>() / total_w;
    auto rms = torch::where(n > 0, (s / n.clamp_min(1e-30)).sqrt(), torch::full({}, NAN)).contiguous();
    fit.rms_before_m.assign(rms.data_ptr<float>(), rms.data_ptr<float>() + rms.numel());
    fit.median_before_m = medians(init.to(torch::kFloat), V, y, w);
  }
  torch::optim::LBFGS lbfgs({phi}, torch::optim::LBFGSOptions(1.0)
                                       .max_iter(o.iterations)
                                       .history_size(20)
                                       .tolerance_grad(1e-9)
                                       .tolerance_change(1e-12)
                                       .line_search_fn("strong_wolfe"));
  Progress progress("regressor fit", o.iterations, "evaluations");
  int64_t evals = 0;
  {
    torch::AutoGradMode on(true);
    lbfgs.step([&] {
      lbfgs.zero_grad();
      auto [s, n] = weighted_sq(torch::softmax(phi / T, 1), V, y, w);
      // In mm^2: metre-scale squared distances (~1e-3) give gradients small enough to trip L-BFGS's
      // tolerances after a few evaluations.
      auto loss = s.sum() * (1e6 / total_w);
      loss.backward();
      if (o.progress) progress.set(std::min<int64_t>(++evals, o.iterations),
                                   fmt::format("rms {:.1f} mm", std::sqrt(loss.item<double>())));
      return loss;
    });
  }
  progress.finish();
  auto W = torch::softmax(phi.detach() / T, 1);
  if (o.prune > 0) {
    // Each row keeps at least its largest weight, so no row can vanish.
    auto keep = (W >= o.prune).logical_or(W == std::get<0>(W.max(1, true)));
    W = torch::where(keep, W, torch::zeros({}, W.options()));
    W = W / W.sum(1, true);
  }
  W = W.contiguous();
  fit.nonzeros = (W > 0).sum().item<int64_t>();
  auto [s, n] = weighted_sq(W, V, y, w);
  fit.loss_after = s.sum().item<double>() / total_w;
  auto rms = torch::where(n > 0, (s / n.clamp_min(1e-30)).sqrt(), torch::full({}, NAN)).contiguous();
  fit.rms_after_m.assign(rms.data_ptr<float>(), rms.data_ptr<float>() + rms.numel());
  fit.median_after_m = medians(W, V, y, w);
  auto ent = (-(W * W.clamp_min(1e-30).log()).sum(1)).exp().contiguous();
  fit.vertices_used.assign(ent.data_ptr<float>(), ent.data_ptr<float>() + ent.numel());
  fit.matrix = W;
  return fit;
}

std::vector<double> regressor_residuals(const at::Tensor& matrix, const at::Tensor& vertices,
                                        const at::Tensor& targets, const at::Tensor& weight) {
  check_shape(vertices, {"N", "V", 3}, "vertices", "regressor residuals", /*finite=*/true);
  check_shape(matrix, {"K", vertices.size(1)}, "matrix", "regressor residuals", /*finite=*/true);
  check_shape(targets, {vertices.size(0), matrix.size(0), 3}, "targets", "regressor residuals");
  check_shape(weight, {vertices.size(0), matrix.size(0)}, "weight", "regressor residuals");
  torch::NoGradGuard ng;
  auto w = weight.to(torch::kFloat);
  auto y = torch::where((w > 0).unsqueeze(-1), targets.to(torch::kFloat), torch::zeros({}, torch::kFloat));
  return medians(matrix.to(torch::kFloat), vertices.to(torch::kFloat), y, w);
}

RowChoice choose_rows(const at::Tensor& learned, const at::Tensor& reference, const at::Tensor& vertices,
                      const at::Tensor& targets, const at::Tensor& weight, double margin_m) {
  check_shape(reference, {"K", "V"}, "reference", "choose_rows", /*finite=*/true);
  check_shape(learned, {reference.size(0), reference.size(1)}, "learned", "choose_rows", /*finite=*/true);
  SF_THROW_IF(!(margin_m >= 0), "choose_rows: margin must be >= 0, got {}", margin_m);
  RowChoice c;
  c.reference_m = regressor_residuals(reference, vertices, targets, weight);
  c.learned_m = regressor_residuals(learned, vertices, targets, weight);
  const int64_t K = reference.size(0);
  c.matrix = reference.to(torch::kFloat).clone();
  c.learned.assign(static_cast<size_t>(K), false);
  for (int64_t k = 0; k < K; ++k) {
    const double a = c.reference_m[k], b = c.learned_m[k];
    if (std::isfinite(a) && std::isfinite(b) && b < a - margin_m) {
      c.matrix[k].copy_(learned[k]);
      c.learned[k] = true;
    }
  }
  return c;
}

}  // namespace skelformer
