#include "skelformer/fit/pose_refine.h"

#include <torch/torch.h>

#include <vector>

#include "skelformer/core/batch_parallel.h"
#include "skelformer/core/check.h"
#include "skelformer/core/tensor_npy.h"
#include "skelformer/fit/sequence_fit.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {


namespace {

// The constant parts of the Jacobian for one shape (see refine_steps), kept sparse: a keypoint is carried by a
// few joints (its regressor's vertices' skinning weights), and each of those joints by its few ancestors.
struct RefineSetup {
  KeypointSkinning skin;    // of the sequence's shape (BodySubset::forward_one_shape)
  at::Tensor rest_joints;   // [J, 3]
  at::Tensor pair_joint;    // [Np] joint i of each (keypoint k, joint i) pair with a non-zero amount
  at::Tensor pair_parts;    // [Np, 3] KeypointSkinning::parts[k, i]
  at::Tensor pair_amount;   // [Np] KeypointSkinning::amount[k, i]
  at::Tensor triple_pair;   // [Nt] pair p, once for each refined joint j at or above its joint i...
  at::Tensor triple_slot;   // [Nt] ...and the slot k * Jr + j that it adds to
  at::Tensor amount_below;  // [K, Jr] sum of amount[k, i] over the joints i at or below j
  at::Tensor parent_index;  // [Jr] index of each refined joint's parent in the global rotations, J for the root
};

RefineSetup make_setup(const BodySubset& subset, const at::Tensor& betas, int64_t Jr) {
  const int64_t J = subset.num_joints();
  const auto device = subset.rest_joint_template().device();
  const auto ks = subset.keypoint_skinning(betas);
  const int64_t K = ks.amount.size(0);
  const auto amount = ks.amount.cpu().contiguous();
  const float* am = amount.data_ptr<float>();
  const auto& parents = subset.parents();
  std::vector<int64_t> pair_k, pair_i, triple_pair, triple_slot;
  std::vector<float> below(K * Jr, 0.0f);
  for (int64_t k = 0; k < K; ++k)
    for (int64_t i = 0; i < J; ++i) {
      if (am[k * J + i] == 0.0f) continue;
      const auto p = static_cast<int64_t>(pair_k.size());
      pair_k.push_back(k);
      pair_i.push_back(i);
      for (int64_t a = i; a >= 0; a = parents[a])
        if (a < Jr) {
          triple_pair.push_back(p);
          triple_slot.push_back(k * Jr + a);
          below[k * Jr + a] += am[k * J + i];
        }
    }
  auto index = [&](const std::vector<int64_t>& v) { return torch::tensor(v, torch::kLong).to(device); };
  RefineSetup su;
  su.skin = ks;
  su.rest_joints = ks.rest_joints;
  auto pk = index(pair_k), pi = index(pair_i);
  su.pair_joint = pi;
  su.pair_parts = ks.parts.index({pk, pi});    // [Np, 3]
  su.pair_amount = ks.amount.index({pk, pi});  // [Np]
  su.triple_pair = index(triple_pair);
  su.triple_slot = index(triple_slot);
  su.amount_below = torch::tensor(below, torch::kFloat).view({K, Jr}).to(device);
  std::vector<int64_t> parent_of(Jr);
  for (int64_t j = 0; j < Jr; ++j) parent_of[j] = parents[j] >= 0 ? parents[j] : J;
  su.parent_index = index(parent_of);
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
  auto ok = (w0 > 0).sum(1) >= std::max<int64_t>(opt.min_keypoints, 1);  // [n]
  auto damping = torch::full({n}, opt.damping, d64);
  auto pose = subset.forward_one_shape(R, betas, su.skin);
  auto t = robust_translation(pose.keypoints, y, w0, 2, opt.inlier_m);
  auto deviation = [&](const at::Tensor& Rc) {  // [n, 3 Jr] log(R_j R_ref,j^T)
    return matrix_to_axis_angle(torch::matmul(Rc.slice(1, 0, Jr), ref.slice(1, 0, Jr).transpose(-1, -2)))
        .reshape({n, 3 * Jr});
  };
  auto energy = [&](const at::Tensor& r, const at::Tensor& w, const at::Tensor& d) {  // [n]
    return ((r * r).sum(-1) * w).sum(1).to(torch::kDouble) + prior * (d * d).sum(1).to(torch::kDouble);
  };
  auto dev = torch::zeros({n, 3 * Jr}, f32);  // deviation(R), kept with R (R starts at ref)
  for (int it = 0; it < opt.iterations; ++it) {
    auto r = pose.keypoints + t.unsqueeze(1) - y;               // [n, K, 3]
    auto w = robust_weights(w0, r.norm(2, -1), opt.inlier_m);  // [n, K]
    const auto& G = pose.global_rotations;                      // [n, J, 3, 3]
    const auto& c = pose.joints;                                // [n, J, 3]
    auto offset = c - (G * su.rest_joints.view({1, -1, 1, 3})).sum(-1);  // t_j - G_j rest_j [n, J, 3]
    // Each (keypoint, joint) pair's part of the posed keypoint, summed into every refined joint at or above
    // the pair's joint, minus the amount carried times that joint's position: a_kj = sum (x - c_j) [n, K, Jr, 3].
    auto Gi = G.index_select(1, su.pair_joint);                                                  // [n, Np, 3, 3]
    auto P = (Gi * su.pair_parts.view({1, -1, 1, 3})).sum(-1) +
             su.pair_amount.view({1, -1, 1}) * offset.index_select(1, su.pair_joint);           // [n, Np, 3]
    auto a = torch::zeros({n, K * Jr, 3}, f32).index_add_(1, su.triple_slot, P.index_select(1, su.triple_pair))
                 .view({n, K, Jr, 3}) -
             su.amount_below.unsqueeze(-1) * c.slice(1, 0, Jr).unsqueeze(1);
    // Steps as world-frame rotations w_j about c_j: d kp_k = sum_j w_j x a_kj + dt, i.e. J_kj = -[a_kj]x and
    // J_kt = I. Then the normal equations need no Jacobian matrix: with C_jl = sum_k w_k a_kj a_kl^T,
    //   H_jl = tr(C_jl) I - C_jl^T,  H_jt = [sum_k w_k a_kj]x,  H_tt = sum_k w_k I,
    //   g_j = sum_k w_k a_kj x r_k,  g_t = sum_k w_k r_k.
    // The local change is phi_j = G_parent(j)^T w_j (R_j <- exp(phi_j) R_j), and |phi_j| = |w_j|, so the prior
    // on phi is the same isotropic prior on w, around -G_parent(j) dev_j.
    auto Gp = torch::cat({G, eye3.expand({n, 1, 3, 3})}, 1).index_select(1, su.parent_index);  // [n, Jr, 3, 3]
    auto A = a.reshape({n, K, 3 * Jr});
    // One product gives C = A^T W A, E = A^T W r and s = A^T w: [n, 3 Jr, 3 Jr + 4].
    auto Z = torch::matmul(A.transpose(1, 2), torch::cat({A, r, torch::ones({n, K, 1}, f32)}, 2) * w.unsqueeze(-1));
    auto C = Z.slice(2, 0, 3 * Jr).view({n, Jr, 3, Jr, 3});
    auto E = Z.slice(2, 3 * Jr, 3 * Jr + 3).reshape({n, Jr, 3, 3});  // E_j[c][d] = sum_k w_k a_kj[c] r_k[d]
    auto s_a = Z.select(2, 3 * Jr + 3).reshape({n, Jr, 3});         // sum_k w_k a_kj
    auto trace = C.diagonal(0, 2, 4).sum(-1);                                               // [n, Jr, Jr]
    auto Hrr = torch::einsum("njl,ab->njalb", {trace, eye3}) - C.permute({0, 1, 4, 3, 2});  // [n, Jr, 3, Jr, 3]
    auto Hrt = skew_matrix(s_a).reshape({n, 3 * Jr, 3});
    auto Htt = w.sum(1).view({n, 1, 1}) * eye3;
    auto H = torch::cat({torch::cat({Hrr.reshape({n, 3 * Jr, 3 * Jr}), Hrt}, 2),
                         torch::cat({Hrt.transpose(1, 2), Htt}, 2)}, 1)
                 .to(torch::kDouble) + torch::diag_embed(prior_diag);
    auto dev_world = (Gp * dev.view({n, Jr, 1, 3})).sum(-1).reshape({n, 3 * Jr});  // G_parent dev (elementwise)
    // g_j = sum_k w_k a_kj x r_k, from E's antisymmetric part.
    auto g_rot = torch::stack({E.select(2, 1).select(2, 2) - E.select(2, 2).select(2, 1),
                               E.select(2, 2).select(2, 0) - E.select(2, 0).select(2, 2),
                               E.select(2, 0).select(2, 1) - E.select(2, 1).select(2, 0)}, -1).reshape({n, 3 * Jr});
    auto g_t = (r * w.unsqueeze(-1)).sum(1);
    auto g = torch::cat({g_rot + prior * dev_world, g_t}, 1).to(torch::kDouble);
    // Damping by the mean of each 3 x 3 diagonal block (not diag(H) itself), so that it does not depend on the
    // world's axes: the steps, like the problem, turn with the input.
    auto block = H.diagonal(0, -2, -1).view({n, Jr + 1, 3}).mean(-1, true).expand({n, Jr + 1, 3}).reshape({n, N});
    H = H + damping.view({n, 1, 1}) * torch::diag_embed(block);
    H = torch::where(ok.view({n, 1, 1}), H, eyeN);
    // H is symmetric positive definite (prior > 0, damping >= 0; identity where the frame is skipped); LU if
    // rounding says otherwise.
    auto [L, info] = torch::linalg_cholesky_ex(H);
    auto x = (info.ne(0).any().item<bool>() ? torch::linalg::solve(H, g.unsqueeze(-1), true)
                                            : torch::cholesky_solve(g.unsqueeze(-1), L))
                 .squeeze(-1).neg().to(torch::kFloat);
    x = torch::where(ok.unsqueeze(1), x, torch::zeros({}, x.options()));
    auto phi = (Gp * x.slice(1, 0, 3 * Jr).reshape({n, Jr, 3, 1})).sum(-2);  // G_parent^T w
    auto Rn = R.clone();
    Rn.slice(1, 0, Jr).copy_(torch::matmul(axis_angle_to_matrix(phi), R.slice(1, 0, Jr)));
    auto tn = t + x.slice(1, 3 * Jr);
    auto pn = subset.forward_one_shape(Rn, betas, su.skin);
    auto dev_n = deviation(Rn);
    auto accept = energy(pn.keypoints + tn.unsqueeze(1) - y, w, dev_n) <= energy(r, w, dev);  // [n]
    damping = torch::where(accept, damping * 0.3, damping * 10.0);
    auto a4 = accept.view({n, 1, 1, 1}), a3 = accept.view({n, 1, 1});
    R = torch::where(a4, Rn, R);
    t = torch::where(accept.view({n, 1}), tn, t);
    dev = torch::where(accept.view({n, 1}), dev_n, dev);
    pose.keypoints = torch::where(a3, pn.keypoints, pose.keypoints);
    pose.joints = torch::where(a3, pn.joints, pose.joints);
    pose.global_rotations = torch::where(a4, pn.global_rotations, pose.global_rotations);
  }
  t = robust_translation(pose.keypoints, y, w0, 2, opt.inlier_m);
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
    out.keypoints = torch::zeros({0, K, 3});
    return out;
  }
  const auto su = make_setup(subset, betas_in, opt.joints);
  SF_THROW_IF(su.amount_below.size(0) != K, "refine_pose: the subset's layout has {} keypoints, the input {}",
              su.amount_below.size(0), K);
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
  // One contiguous part of the frames per thread (core/batch_parallel.h), each in batches of opt.batch; every
  // batch's answer is written into its frames of the result (the parts are disjoint), so memory is the result's
  // plus one batch's work per thread.
  out.rotations = torch::empty({F, J, 3, 3});  // [F, J, 3, 3]
  out.trans = torch::empty({F, 3});            // [F, 3]
  out.keypoints = torch::empty({F, K, 3});     // [F, K, 3]
  auto run = [&](int64_t /*part*/, int64_t begin, int64_t end) {
    torch::NoGradGuard thread_ng;  // grad mode is per thread
    for (int64_t s = begin; s < end; s += opt.batch) {
      const int64_t e = std::min(end, s + opt.batch);
      auto idx = torch::arange(s, e, torch::kLong);
      auto r = refine_steps(subset, su, chunk(rotations, idx), chunk(keypoints, idx), chunk(weight, idx), betas,
                            out.prior, opt);
      out.rotations.slice(0, s, e).copy_(r.R);
      out.trans.slice(0, s, e).copy_(r.t);
      out.keypoints.slice(0, s, e).copy_(r.keypoints);
    }
  };
  const bool split = device.is_cpu() && for_each_batch_part(F, 64, run) > 0;
  if (!split) run(0, 0, F);
  return out;
}

}  // namespace skelformer
