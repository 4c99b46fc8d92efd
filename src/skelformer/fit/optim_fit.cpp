#include "skelformer/fit/optim_fit.h"

#include <torch/torch.h>

#include <algorithm>

#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/core/tensor_npy.h"
#include "skelformer/fit/sequence_fit.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

constexpr int64_t kBodyJoints = 22;  // root + the prior's 21 joints

// One batch's constants.
struct Problem {
  at::Tensor root0;      // [B, 3, 3] start root rotation
  at::Tensor x0, h0;     // [B, 21, 3], [B, Jh, 3] start axis-angles (body, fingers)
  at::Tensor y, w;       // [B, K, 3], [B, K]
  at::Tensor previous;   // [P, 22, 3] (P <= 2) the previous chunk's last body joints (temporal), or undefined
};

struct Variables {
  at::Tensor x, dr, h, t;  // [B, 21, 3], [B, 3], [B, Jh, 3], [B, 3]
  std::vector<at::Tensor> list() const { return h.size(1) > 0 ? std::vector{x, dr, h, t} : std::vector{x, dr, t}; }
};

at::Tensor pose_of(const Problem& p, const Variables& v) {
  auto root = torch::matmul(p.root0, axis_angle_to_matrix(v.dr)).unsqueeze(1);
  return torch::cat({root, axis_angle_to_matrix(v.x), axis_angle_to_matrix(v.h)}, 1);  // [B, J, 3, 3]
}

// SMPLify's bending term: exp(s * value)^2 for the elbows' y and knees' x values (joints 18, 19, 4, 5), large
// when they bend backwards. x [B, 21, 3] (joint j at row j - 1) -> [B].
at::Tensor bend_term(const at::Tensor& x) {
  auto v = torch::stack({x.select(1, 17).select(1, 1), -x.select(1, 18).select(1, 1), -x.select(1, 3).select(1, 0),
                         -x.select(1, 4).select(1, 0)}, 1);
  return v.exp().pow(2).sum(1);
}

struct Energy {
  at::Tensor per_frame;  // [B]
  at::Tensor total;      // scalar (with the temporal term)
  at::Tensor keypoints;  // [B, K, 3]
  at::Tensor joints;     // [B, 22, 3] body joints, translated
};

Energy energy(const BodySubset& subset, const PoseGmm& prior, const KeypointSkinning& skin, const at::Tensor& betas,
              const Problem& p, const Variables& v, const OptimFitOptions& o, double lambda, bool temporal) {
  const int64_t B = v.x.size(0);
  auto out = subset.forward_one_shape(pose_of(p, v), betas, skin);
  auto kp = out.keypoints + v.t.unsqueeze(1);
  auto s = (kp - p.y).pow(2).sum(-1);                                  // [B, K] squared residuals
  const double c2 = o.robust_m * o.robust_m;
  auto data = (p.w * s * c2 / (s + c2)).sum(1) / (2 * o.sigma_m * o.sigma_m);
  auto xf = v.x.reshape({B, -1});
  auto e = data + lambda * (prior.nll(xf) + o.bend_weight * bend_term(v.x)) + o.limit_weight * prior.limit_penalty(xf);
  if (v.h.size(1) > 0)
    e = e + (v.h - p.h0).pow(2).sum({1, 2}) / (2 * o.hand_sigma_rad * o.hand_sigma_rad);
  if (o.anchor_sigma_rad > 0)
    e = e + (v.x - p.x0).pow(2).sum({1, 2}) / (2 * o.anchor_sigma_rad * o.anchor_sigma_rad);
  Energy r;
  r.per_frame = e;
  r.total = e.sum();
  r.keypoints = kp;
  r.joints = out.joints.slice(1, 0, kBodyJoints) + v.t.unsqueeze(1);
  if (temporal) {
    auto J = p.previous.defined() ? torch::cat({p.previous.to(r.joints.dtype()), r.joints}) : r.joints;
    if (J.size(0) >= 3) {
      const double a = o.accel_sigma / (o.fps * o.fps);  // metres per frame^2
      auto acc2 = (J.slice(0, 2) - 2 * J.slice(0, 1, -1) + J.slice(0, 0, -2)).pow(2).sum(-1);  // [B', 22]
      // Geman-McClure: |acc|^2 / (2 a^2) below ~3 a, bounded beyond, so that a jump in the input (a tracking
      // switch) or a fast move costs a constant instead of pulling the frames off their keypoints.
      const double d2 = 9 * a * a;
      r.total = r.total + (acc2 * d2 / (acc2 + d2)).sum() / (2 * a * a);
    }
  }
  return r;
}

}  // namespace

void OptimFitOptions::validate() const {
  SF_THROW_IF(stages.empty(), "optim fit: at least one stage is needed");
  for (double s : stages) SF_THROW_IF(!(s >= 0), "optim fit: stage prior weights must be >= 0, got {}", s);
  SF_THROW_IF(iterations < 1, "optim fit: iterations must be >= 1, got {}", iterations);
  SF_THROW_IF(!(sigma_m > 0) || !(robust_m > 0), "optim fit: sigma_m and robust_m must be > 0");
  SF_THROW_IF(!(limit_weight >= 0) || !(bend_weight >= 0), "optim fit: limit and bend weights must be >= 0");
  SF_THROW_IF(!(hand_sigma_rad > 0), "optim fit: hand_sigma_rad must be > 0");
  SF_THROW_IF(!(anchor_sigma_rad >= 0), "optim fit: anchor_sigma_rad must be >= 0 (0 = no anchor)");
  SF_THROW_IF(temporal && !(accel_sigma > 0 && fps > 0), "optim fit: accel_sigma and fps must be > 0");
  SF_THROW_IF(batch < 1, "optim fit: batch must be >= 1, got {}", batch);
  SF_THROW_IF(fit_shape && !(shape_prior > 0), "optim fit: shape_prior must be > 0, got {}", shape_prior);
}

OptimFit fit_body_optim(const BodySubset& subset, const PoseGmm& prior, const at::Tensor& rotations_in,
                        const at::Tensor& betas_in, const at::Tensor& trans_in, const at::Tensor& keypoints,
                        const at::Tensor& weight, const OptimFitOptions& o) {
  o.validate();
  const int64_t J = subset.num_joints();
  SF_THROW_IF(prior.first_joint != 1 || prior.num_joints != kBodyJoints - 1 || J < kBodyJoints,
              "optim fit: the pose prior must cover joints 1-21 of an SMPL-family skeleton (got joints {}-{} for a "
              "{}-joint body)", prior.first_joint, prior.first_joint + prior.num_joints - 1, J);
  check_shape(rotations_in, {"F", Dim("J", J), 3, 3}, "rotations", "optim fit", true);
  const int64_t F = rotations_in.size(0);
  check_shape(trans_in, {Dim("F", F), 3}, "trans", "optim fit", true);
  check_shape(keypoints, {Dim("F", F), "K", 3}, "keypoints", "optim fit", true);
  check_shape(weight, {Dim("F", F), Dim("K", keypoints.size(1))}, "weight", "optim fit", true);
  check_shape(betas_in, {"S"}, "betas", "optim fit", true);
  auto R = rotations_in.to(torch::kFloat).clone();
  auto T = trans_in.to(torch::kFloat).clone();
  auto betas = betas_in.to(torch::kFloat).clone();
  const auto betas0 = betas.clone();
  auto y = keypoints.to(torch::kFloat), w = weight.to(torch::kFloat);
  OptimFit fit;
  if (F == 0) {
    fit.rotations = R, fit.trans = T, fit.betas = betas, fit.keypoints = torch::zeros({0, keypoints.size(1), 3});
    return fit;
  }
  auto aa = matrix_to_axis_angle(R);  // [F, J, 3]
  const auto x0_all = aa.slice(1, 1, kBodyJoints).clone(), h0_all = aa.slice(1, kBodyJoints).clone();
  std::vector<at::Tensor> kp_parts;
  Progress progress("optim fit", F * static_cast<int64_t>(o.stages.size()), "frames");
  for (size_t stage = 0; stage < o.stages.size(); ++stage) {
    const bool last = stage + 1 == o.stages.size();
    const bool temporal = o.temporal && last;  // per-frame stages first, then the sequence
    if (stage > 0 && o.fit_shape) {  // the shape for the poses so far (closed form, sequence_fit.h)
      ShapeFitOptions sf;
      sf.prior = o.shape_prior;
      torch::NoGradGuard ng;
      betas = fit_sequence_betas(subset, R, y, w, betas0, sf);
    }
    auto skin = subset.keypoint_skinning(betas);
    at::Tensor previous;
    aa = matrix_to_axis_angle(R);
    for (int64_t s = 0; s < F; s += o.batch) {
      const int64_t e = std::min(F, s + o.batch);
      Problem p;
      p.root0 = R.slice(0, s, e).select(1, 0).clone();
      p.x0 = x0_all.slice(0, s, e);
      p.h0 = h0_all.slice(0, s, e);
      p.y = y.slice(0, s, e), p.w = w.slice(0, s, e);
      if (temporal && previous.defined()) p.previous = previous;
      Variables v;
      v.x = aa.slice(0, s, e).slice(1, 1, kBodyJoints).clone().requires_grad_(true);
      v.dr = torch::zeros({e - s, 3}).requires_grad_(true);
      v.h = aa.slice(0, s, e).slice(1, kBodyJoints).clone().requires_grad_(true);
      v.t = T.slice(0, s, e).clone().requires_grad_(true);
      const double lambda = o.stages[stage];
      if (last) {
        torch::NoGradGuard ng;
        fit.energy_start += energy(subset, prior, skin, betas, p, v, o, lambda, temporal).total.item<double>();
      }
      torch::optim::LBFGS lbfgs(v.list(), torch::optim::LBFGSOptions(1.0)
                                              .max_iter(o.iterations)
                                              .history_size(10)
                                              .tolerance_grad(1e-7)
                                              .tolerance_change(1e-10)
                                              .line_search_fn("strong_wolfe"));
      lbfgs.step([&] {
        lbfgs.zero_grad();
        auto en = energy(subset, prior, skin, betas, p, v, o, lambda, temporal).total;
        en.backward();
        return en;
      });
      torch::NoGradGuard ng;
      auto en = energy(subset, prior, skin, betas, p, v, o, lambda, temporal);
      if (last) fit.energy_end += en.total.item<double>(), kp_parts.push_back(en.keypoints.detach());
      R.slice(0, s, e).copy_(pose_of(p, v));
      T.slice(0, s, e).copy_(v.t);
      if (temporal) previous = en.joints.slice(0, std::max<int64_t>(0, e - s - 2)).detach();
      progress.advance(e - s);
    }
  }
  progress.finish();
  fit.rotations = R;
  fit.trans = T;
  fit.betas = betas;
  fit.keypoints = torch::cat(kp_parts);
  fit.energy_start /= F, fit.energy_end /= F;
  return fit;
}

}  // namespace skelformer
