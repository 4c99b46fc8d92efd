#include "skelformer/fit/sequence_fit.h"

#include <torch/torch.h>

#include "skelformer/core/check.h"
#include "skelformer/core/tensor_npy.h"
#include "skelformer/geometry/procrustes.h"

namespace skelformer {
namespace {

void check_inputs(const at::Tensor& R, const at::Tensor& kp, const at::Tensor& w, const char* fn) {
  check_shape(R, {"F", "J", 3, 3}, "rotations", fn);
  check_shape(kp, {Dim("F", R.size(0)), "K", 3}, "keypoints", fn);
  check_shape(w, {Dim("F", R.size(0)), Dim("K", kp.size(1))}, "weight", fn);
}

}  // namespace

at::Tensor robust_weights(const at::Tensor& w, const at::Tensor& residual, double inlier_m) {
  return w * torch::clamp_max(inlier_m / residual.clamp_min(1e-9), 1.0);
}

at::Tensor robust_translation(const at::Tensor& kp, const at::Tensor& y, const at::Tensor& w0, int reweightings,
                              double inlier_m) {
  auto diff = y - kp;
  auto w = w0.unsqueeze(-1);
  auto t = (diff * w).sum(1) / w.sum(1).clamp_min(1e-9);
  for (int pass = 0; pass < reweightings; ++pass) {
    w = robust_weights(w0, (diff - t.unsqueeze(1)).norm(2, -1), inlier_m).unsqueeze(-1);
    t = (diff * w).sum(1) / w.sum(1).clamp_min(1e-9);
  }
  return t;
}


at::Tensor fit_sequence_betas(const BodySubset& subset, const at::Tensor& rotations, const at::Tensor& keypoints,
                              const at::Tensor& weight, const at::Tensor& betas_init, const ShapeFitOptions& opt) {
  opt.validate();
  check_inputs(rotations, keypoints, weight, "fit_sequence_betas");
  check_shape(betas_init, {"S"}, "betas_init", "fit_sequence_betas");
  torch::NoGradGuard ng;
  const auto f32 = torch::TensorOptions().dtype(torch::kFloat);
  const int64_t F = rotations.size(0), S = betas_init.size(0), K = keypoints.size(1);
  const auto b0 = betas_init.to(torch::kCPU, torch::kFloat);
  if (F == 0) return b0.clone();
  const auto device = subset.rest_joint_template().device();
  const int64_t n = std::min(F, opt.max_frames);
  auto sel = torch::linspace(0, static_cast<double>(F - 1), n, torch::kDouble).round().to(torch::kLong);
  // Keypoints for b = 0 and for each unit b = e_i: [n, S + 1, K, 3]. Each is one shape posed n times, so its
  // keypoints come from that shape's keypoint skinning (forward_one_shape) instead of skinning every support
  // vertex of n (S + 1) bodies.
  auto basis = torch::cat({torch::zeros({1, S}, f32), torch::eye(S, f32)}).to(device);  // [S + 1, S]
  auto R = rotations.index_select(0, sel).to(device, torch::kFloat);
  std::vector<at::Tensor> per_shape;
  for (int64_t i = 0; i <= S; ++i) {
    auto b_i = basis[i];
    per_shape.push_back(subset.forward_one_shape(R, b_i, subset.keypoint_skinning(b_i)).keypoints.cpu());
  }
  auto out = torch::stack(per_shape, 1);
  auto k0 = out.select(1, 0);
  auto A = (out.slice(1, 1) - k0.unsqueeze(1)).permute({0, 2, 3, 1}).contiguous();  // [n, K, 3, S]
  auto y = keypoints.index_select(0, sel).to(torch::kCPU, torch::kFloat) - k0;       // [n, K, 3]
  auto w0 = weight.index_select(0, sel).to(torch::kCPU, torch::kFloat);              // [n, K]
  if (!(w0.sum().item<double>() > 0)) return b0.clone();
  auto w = w0;
  auto b = b0;
  const auto eye = torch::eye(S, torch::TensorOptions().dtype(torch::kDouble));
  for (int pass = 0; pass <= opt.reweightings; ++pass) {
    // The per-frame translation is eliminated by centring A and y on their weighted means.
    auto ws = w.sum(1).clamp_min(1e-12).view({n, 1, 1, 1});
    auto w4 = w.view({n, K, 1, 1});
    auto Ac = A - (A * w4).sum(1, true) / ws;
    auto yc = y - (y * w.unsqueeze(-1)).sum(1, true) / ws.view({n, 1, 1});
    auto Af = Ac.reshape({-1, S}).to(torch::kDouble);
    auto Aw = (Ac * w4).reshape({-1, S}).to(torch::kDouble);
    auto M = torch::matmul(Aw.t(), Af) + opt.prior * eye;
    auto v = torch::matmul(Aw.t(), yc.reshape({-1, 1}).to(torch::kDouble)) + opt.prior * b0.to(torch::kDouble).unsqueeze(1);
    b = torch::linalg::solve(M, v, true).squeeze(1).to(torch::kFloat);
    if (pass < opt.reweightings)
      w = robust_weights(w0, (torch::matmul(Ac, b) - yc).norm(2, -1), opt.inlier_m);
  }
  return b;
}

RootFit fit_root(const BodySubset& subset, const at::Tensor& rotations, const at::Tensor& betas,
                 const at::Tensor& keypoints, const at::Tensor& weight, const RootFitOptions& opt) {
  check_inputs(rotations, keypoints, weight, "fit_root");
  check_shape(betas, {"S"}, "betas", "fit_root");
  SF_THROW_IF(opt.batch < 1 || opt.reweightings < 0 || !(opt.inlier_m > 0),
              "fit_root: batch >= 1, reweightings >= 0 and inlier_m > 0 expected");
  torch::NoGradGuard ng;
  const auto device = subset.rest_joint_template().device();
  const int64_t F = rotations.size(0);
  const auto b = betas.to(device, torch::kFloat);
  const auto skin = subset.keypoint_skinning(b);
  // Each batch's answer goes straight into the result (no parts kept for a concatenation).
  RootFit fit{torch::empty({F, 3, 3}), torch::empty({F, 3})};  // root [F, 3, 3], trans [F, 3]
  for (int64_t s = 0; s < F; s += opt.batch) {
    const int64_t e = std::min(F, s + opt.batch), n = e - s;
    auto R = rotations.slice(0, s, e).to(torch::kCPU, torch::kFloat);
    auto sub = subset.forward_one_shape(R.to(device), b, skin);
    auto pred = sub.keypoints.cpu();  // [n, K, 3]
    auto y = keypoints.slice(0, s, e).to(torch::kCPU, torch::kFloat);
    auto w0 = weight.slice(0, s, e).to(torch::kCPU, torch::kFloat);
    auto root = R.select(1, 0);
    if (opt.rotate) {
      auto ok = (w0 > 0).sum(1) >= opt.min_keypoints;  // [n]
      auto w_ok = torch::where(ok.unsqueeze(1), w0, torch::ones_like(w0));
      auto rw = w_ok;
      Similarity q;
      for (int pass = 0; pass <= opt.reweightings; ++pass) {
        q = rigid_procrustes(pred, y, rw);
        if (pass < opt.reweightings)
          rw = torch::where(ok.unsqueeze(1), robust_weights(w0, (apply_similarity(q, pred) - y).norm(2, -1), opt.inlier_m),
                            w_ok);
      }
      auto Q = torch::where(ok.view({n, 1, 1}), q.rotation, torch::eye(3).expand({n, 3, 3}));
      auto j0 = sub.joints.select(1, 0).cpu().unsqueeze(1);  // [n, 1, 3] the root joint (fixed by Q)
      pred = torch::matmul(pred - j0, Q.transpose(1, 2)) + j0;
      root = torch::matmul(Q, root);
    }
    fit.root.slice(0, s, e).copy_(root);
    fit.trans.slice(0, s, e).copy_(robust_translation(pred, y, w0, opt.reweightings, opt.inlier_m));
  }
  return fit;
}

}  // namespace skelformer
