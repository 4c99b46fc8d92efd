#include "skelformer/ik/pose_refine.h"

#include <torch/torch.h>

#include <vector>

#include "skelformer/core/check.h"
#include "skelformer/core/tensor_npy.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

// Down-weights residuals [.., K] beyond `inlier_m`: w * min(1, inlier_m / r).
at::Tensor robust_weights(const at::Tensor& w, const at::Tensor& residual, double inlier_m) {
  return w * torch::clamp_max(inlier_m / residual.clamp_min(1e-9), 1.0);
}

// The translation that moves kp [n, K, 3] onto y in the robust weighted least-squares sense: [n, 3].
at::Tensor fit_translation(const at::Tensor& kp, const at::Tensor& y, const at::Tensor& w0, double inlier_m) {
  auto diff = y - kp;
  auto w = w0.unsqueeze(-1);
  auto t = (diff * w).sum(1) / w.sum(1).clamp_min(1e-9);
  for (int pass = 0; pass < 2; ++pass) {
    w = robust_weights(w0, (diff - t.unsqueeze(1)).norm(2, -1), inlier_m).unsqueeze(-1);
    t = (diff * w).sum(1) / w.sum(1).clamp_min(1e-9);
  }
  return t;
}

}  // namespace

void PoseRefineOptions::validate(int64_t num_joints) const {
  SF_THROW_IF(iterations < 0, "pose refinement: iterations must be >= 0, got {}", iterations);
  SF_THROW_IF(!(prior > 0) && !adaptive_prior, "pose refinement: prior must be > 0, got {}", prior);
  SF_THROW_IF(adaptive_prior && !(rotation_sigma > 0 && noise_floor_m > 0 && probe_prior > 0 && probe_frames >= 1),
              "pose refinement: rotation_sigma, noise_floor_m, probe_prior > 0 and probe_frames >= 1 expected");
  SF_THROW_IF(joints < 1 || joints > num_joints, "pose refinement: joints must be in [1, {}], got {}", num_joints,
              joints);
  SF_THROW_IF(!(inlier_m > 0) || batch < 1 || min_keypoints < 0 || !(damping >= 0),
              "pose refinement: inlier_m > 0, batch >= 1, min_keypoints >= 0 and damping >= 0 expected");
}

namespace {

// The constant parts of the Jacobian for one shape (see refine_steps).
struct RefineSetup {
  KeypointSkinning ks;
  at::Tensor M;             // [J, Jr] 1 where joint i is refined joint j or one of its descendants
  at::Tensor parent_index;  // [Jr] index of each refined joint's parent in the global rotations, J for the root
  at::Tensor amount_below;  // [K, Jr] sum over j's subtree of ks.amount
};

RefineSetup make_setup(const BodySubset& subset, const at::Tensor& betas, int64_t Jr) {
  const int64_t J = subset.num_joints();
  const auto device = subset.rest_joint_template().device();
  RefineSetup su;
  su.ks = subset.keypoint_skinning(betas);
  const auto& parents = subset.parents();
  std::vector<float> desc(J * Jr, 0.0f);
  std::vector<int64_t> parent_of(Jr);
  for (int64_t i = 0; i < J; ++i)
    for (int64_t a = i; a >= 0; a = parents[a])
      if (a < Jr) desc[i * Jr + a] = 1.0f;
  for (int64_t j = 0; j < Jr; ++j) parent_of[j] = parents[j] >= 0 ? parents[j] : J;
  su.M = torch::tensor(desc, torch::kFloat).view({J, Jr}).to(device);
  su.parent_index = torch::tensor(parent_of, torch::kLong).to(device);
  su.amount_below = torch::matmul(su.ks.amount, su.M);
  return su;
}

struct Refined {
  at::Tensor R, t, keypoints;  // [n, J, 3, 3], [n, 3], [n, K, 3] posed keypoints with t
};

// Levenberg-Marquardt steps for n frames: ref [n, J, 3, 3] (start and prior), y [n, K, 3], w0 [n, K], betas
// [S]. Each frame keeps its own damping: a step that raises the frame's energy is refused and the damping
// grows; an accepted one shrinks it (near the answer the steps are Gauss-Newton steps).
Refined refine_steps(const BodySubset& subset, const RefineSetup& su, const at::Tensor& ref, const at::Tensor& y,
                     const at::Tensor& w0, const at::Tensor& betas, double prior, const PoseRefineOptions& opt) {
  const int64_t n = ref.size(0), K = y.size(1), Jr = opt.joints, N = 3 * Jr + 3;
  const auto f32 = ref.options();
  auto eye3 = torch::eye(3, f32);
  auto d64 = torch::TensorOptions().dtype(torch::kDouble).device(ref.device());
  auto prior_diag = torch::cat({torch::full({3 * Jr}, prior, d64), torch::full({3}, 1e-9, d64)});
  auto eyeN = torch::eye(N, d64);
  auto R = ref.clone();
  auto b = betas.unsqueeze(0).expand({n, betas.size(0)});
  auto ok = (w0 > 0).sum(1) >= std::max<int64_t>(opt.min_keypoints, 1);  // [n]
  auto damping = torch::full({n}, opt.damping, d64);
  auto pose = subset.forward(R, b);
  auto t = fit_translation(pose.keypoints, y, w0, opt.inlier_m);
  auto deviation = [&](const at::Tensor& Rc) {  // [n, 3 Jr] log(R_j R_ref,j^T)
    return matrix_to_axis_angle(torch::matmul(Rc.slice(1, 0, Jr), ref.slice(1, 0, Jr).transpose(-1, -2)))
        .reshape({n, 3 * Jr});
  };
  auto energy = [&](const at::Tensor& r, const at::Tensor& w, const at::Tensor& dev) {  // [n]
    return ((r * r).sum(-1) * w).sum(1).to(torch::kDouble) + prior * (dev * dev).sum(1).to(torch::kDouble);
  };
  for (int it = 0; it < opt.iterations; ++it) {
    auto r = pose.keypoints + t.unsqueeze(1) - y;               // [n, K, 3]
    auto w = robust_weights(w0, r.norm(2, -1), opt.inlier_m);  // [n, K]
    const auto& G = pose.global_rotations;                      // [n, J, 3, 3]
    const auto& c = pose.joints;                                // [n, J, 3]
    auto offset = c - torch::matmul(G, su.ks.rest_joints.unsqueeze(-1)).squeeze(-1);  // [n, J, 3]
    // Each joint's part of each posed keypoint, then summed over the subtree of every refined joint.
    auto P = torch::einsum("njab,kjb->nkja", {G, su.ks.parts}) + su.ks.amount.unsqueeze(-1) * offset.unsqueeze(1);
    auto a = torch::einsum("nkic,ij->nkjc", {P, su.M}) -
             su.amount_below.unsqueeze(-1) * c.slice(1, 0, Jr).unsqueeze(1);  // [n, K, Jr, 3]
    // d kp_k = w x a_kj = -[a_kj]x w, with w = G_parent(j) phi_j for R_j <- exp(phi_j) R_j.
    auto Gp = torch::cat({G, eye3.expand({n, 1, 3, 3})}, 1).index_select(1, su.parent_index);  // [n, Jr, 3, 3]
    auto Jrot = -torch::matmul(skew_matrix(a), Gp.unsqueeze(1));  // [n, K, Jr, 3, 3]
    auto Jac = torch::cat({Jrot.permute({0, 1, 3, 2, 4}).reshape({n, K, 3, 3 * Jr}), eye3.expand({n, K, 3, 3})}, -1)
                   .reshape({n, 3 * K, N});
    auto JtW = (Jac * w.repeat_interleave(3, 1).unsqueeze(-1)).transpose(1, 2);  // [n, N, 3K]
    auto dev = deviation(R);
    auto H = torch::matmul(JtW, Jac).to(torch::kDouble) + torch::diag_embed(prior_diag);
    auto g = torch::matmul(JtW, r.reshape({n, 3 * K, 1})).to(torch::kDouble).squeeze(-1);
    g.slice(1, 0, 3 * Jr).add_(dev.to(torch::kDouble), prior);
    H = H + damping.view({n, 1, 1}) * torch::diag_embed(H.diagonal(0, -2, -1));
    H = torch::where(ok.view({n, 1, 1}), H, eyeN);
    auto x = -torch::linalg::solve(H, g.unsqueeze(-1), true).squeeze(-1).to(torch::kFloat);
    x = torch::where(ok.unsqueeze(1), x, torch::zeros({}, x.options()));
    auto Rn = R.clone();
    Rn.slice(1, 0, Jr).copy_(torch::matmul(axis_angle_to_matrix(x.slice(1, 0, 3 * Jr).view({n, Jr, 3})), R.slice(1, 0, Jr)));
    auto tn = t + x.slice(1, 3 * Jr);
    auto pn = subset.forward(Rn, b);
    auto accept = energy(pn.keypoints + tn.unsqueeze(1) - y, w, deviation(Rn)) <= energy(r, w, dev);  // [n]
    damping = torch::where(accept, damping * 0.3, damping * 10.0);
    auto a4 = accept.view({n, 1, 1, 1}), a3 = accept.view({n, 1, 1});
    R = torch::where(a4, Rn, R);
    t = torch::where(accept.view({n, 1}), tn, t);
    pose.keypoints = torch::where(a3, pn.keypoints, pose.keypoints);
    pose.joints = torch::where(a3, pn.joints, pose.joints);
    pose.global_rotations = torch::where(a4, pn.global_rotations, pose.global_rotations);
  }
  t = fit_translation(pose.keypoints, y, w0, opt.inlier_m);
  return {R, t, pose.keypoints + t.unsqueeze(1)};
}

}  // namespace

PoseRefine refine_pose(const BodySubset& subset, const at::Tensor& rotations, const at::Tensor& betas_in,
                       const at::Tensor& keypoints, const at::Tensor& weight, const PoseRefineOptions& opt) {
  const int64_t J = subset.num_joints();
  opt.validate(J);
  check_shape(rotations, {"F", Dim("J", J), 3, 3}, "rotations", "refine_pose");
  check_shape(keypoints, {Dim("F", rotations.size(0)), "K", 3}, "keypoints", "refine_pose");
  check_shape(weight, {Dim("F", rotations.size(0)), Dim("K", keypoints.size(1))}, "weight", "refine_pose");
  check_shape(betas_in, {"S"}, "betas", "refine_pose");
  torch::NoGradGuard ng;
  const auto device = subset.rest_joint_template().device();
  const int64_t F = rotations.size(0), K = keypoints.size(1);
  PoseRefine out;
  out.prior = opt.prior;
  if (F == 0) {
    out.rotations = torch::zeros({0, J, 3, 3});
    out.trans = torch::zeros({0, 3});
    return out;
  }
  const auto su = make_setup(subset, betas_in, opt.joints);
  SF_THROW_IF(su.ks.parts.size(0) != K, "refine_pose: the subset's layout has {} keypoints, the input {}",
              su.ks.parts.size(0), K);
  const auto betas = betas_in.to(device, torch::kFloat);
  auto chunk = [&](const at::Tensor& x, const at::Tensor& index) { return x.index_select(0, index).to(device, torch::kFloat); };
  if (opt.adaptive_prior) {
    // The noise of the keypoints from a probe fit on up to probe_frames frames: the median distance of the
    // fitted keypoints from the input, over the keypoints that count, as a per-axis sigma (the median of a 3D
    // Gaussian's norm is 1.538 sigma). The prior follows the MAP weighting (sigma / rotation_sigma)^2.
    const int64_t n = std::min(F, opt.probe_frames);
    auto sel = torch::linspace(0, static_cast<double>(F - 1), n, torch::kDouble).round().to(torch::kLong);
    auto y = chunk(keypoints, sel), w0 = chunk(weight, sel);
    auto probe = refine_steps(subset, su, chunk(rotations, sel), y, w0, betas, opt.probe_prior, opt);
    auto residual = (probe.keypoints - y).norm(2, -1).masked_select(w0 > 0);
    if (residual.numel() > 0) {
      out.noise_m = residual.median().item<double>() / 1.538;
      const double sigma = std::max(out.noise_m, opt.noise_floor_m);
      out.prior = sigma * sigma / (opt.rotation_sigma * opt.rotation_sigma);
    }
  }
  std::vector<at::Tensor> out_R, out_t;
  for (int64_t s = 0; s < F; s += opt.batch) {
    auto idx = torch::arange(s, std::min(F, s + opt.batch), torch::kLong);
    auto r = refine_steps(subset, su, chunk(rotations, idx), chunk(keypoints, idx), chunk(weight, idx), betas,
                          out.prior, opt);
    out_R.push_back(r.R.cpu());
    out_t.push_back(r.t.cpu());
  }
  out.rotations = torch::cat(out_R);
  out.trans = torch::cat(out_t);
  return out;
}

}  // namespace skelformer
