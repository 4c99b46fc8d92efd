#include "skelformer/ik/solver.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/core/tensor_npy.h"
#include "skelformer/fit/pose_refine.h"
#include "skelformer/fit/sequence_fit.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/ik/mirroring.h"
#include "skelformer/keypoints/layout.h"

namespace skelformer {

namespace {

// SolveOptions::finger_rotations, when given, replace joints 22.. of rotations [F, J, 3, 3] (before the fits).
void use_known_fingers(const SolveOptions& opt, at::Tensor& rotations) {
  if (!opt.finger_rotations.defined()) return;
  check_shape(opt.finger_rotations, {Dim("F", rotations.size(0)), Dim("J - 22", rotations.size(1) - kSmplhBodyJoints), 3, 3},
              "finger_rotations", "solve");
  rotations.slice(1, kSmplhBodyJoints).copy_(opt.finger_rotations);
}

RootFitOptions root_fit_options(const SolveOptions& opt) {
  RootFitOptions rf;
  rf.rotate = opt.refine_root;
  rf.reweightings = opt.trans_iterations;
  rf.batch = opt.batch;
  return rf;
}

}  // namespace

void SolveOptions::validate() const {
  SolveSettings::validate();
  const auto& names = solvers();
  SF_THROW_IF(std::find(names.begin(), names.end(), solver) == names.end(),
              "solve: unknown solver '{}' (expected transformer, optim, optim-temporal or transformer+refine)", solver);
  SF_THROW_IF(solver != "transformer" && pose_prior_gmm == nullptr, "solve: solver '{}' needs the learned pose prior",
              solver);
  SF_THROW_IF(!(refine_anchor_rad > 0), "solve: refine_anchor_rad must be > 0, got {}", refine_anchor_rad);
  SF_THROW_IF(!(refine_max_error_gain >= 1), "solve: refine_max_error_gain must be >= 1, got {}", refine_max_error_gain);
  SF_THROW_IF(!(fps > 0), "solve: fps must be > 0, got {}", fps);
  if (solver != "transformer") optim.validate();
}

const std::vector<std::string>& SolveOptions::solvers() {
  static const std::vector<std::string> names = {"transformer", "optim", "optim-temporal", "transformer+refine"};
  return names;
}

IkSolver::IkSolver(LoadedWeights w, const BodyModel& body, const std::string& wpath, at::Device device)
    : weights_(std::move(w)),
      body_((check_weights_compatible(weights_.meta, body, wpath), body.to(device))),
      subset_(body, weights_.meta.layout, /*loss_vertices=*/1),
      device_(device) {
  subset_.to(device);
  weights_.model->to(device);
  weights_.model->eval();
  auto flip = get_layout(weights_.meta.layout).flip_permutation();
  keypoint_flip_.assign(flip.begin(), flip.end());
  SF_THROW_IF(body.num_joints() != kSmplhJoints, "solve: the mirror test needs an SMPL+H skeleton (52 joints)");
}

std::pair<at::Tensor, at::Tensor> predict_with_mirror_test(SkelFormer& model, const at::Tensor& kp,
                                                           const at::Tensor& vis,
                                                           const std::vector<int64_t>& keypoint_flip,
                                                           bool mirror_test) {
  torch::NoGradGuard ng;
  if (!mirror_test) {
    auto out = infer(model, kp, vis);
    return {out.rotations, out.betas};
  }
  // Both passes in one batch: twice the work per call, so the batch-parallel split has more to share.
  const int64_t B = kp.size(0);
  auto both = infer(model, torch::cat({kp, mirror_points(kp, keypoint_flip)}),
                    torch::cat({vis, permute_points(vis, keypoint_flip)}));
  auto back = mirror_rotations(both.rotations.slice(0, B), smplh_flip_permutation());
  return {rotation_midpoint(both.rotations.slice(0, 0, B), back),  // = svd_orthogonalize of the sum
          0.5 * (both.betas.slice(0, 0, B) + both.betas.slice(0, B))};
}

std::pair<at::Tensor, at::Tensor> IkSolver::predict(const at::Tensor& kp, const at::Tensor& vis,
                                                    bool mirror_test) const {
  SkelFormer model = weights_.model;  // shares the module; forward() is not const
  return predict_with_mirror_test(model, kp, vis, keypoint_flip_, mirror_test);
}

SolveResult IkSolver::solve(const at::Tensor& keypoints_in, const at::Tensor& confidence_in,
                            const std::string& layout, const SolveOptions& opt) const {
  opt.validate();
  check_shape(keypoints_in, {"F", "K", 3}, "keypoints", "solve");
  check_shape(confidence_in, {Dim("F", keypoints_in.size(0)), Dim("K", keypoints_in.size(1))}, "confidence", "solve");
  const auto& model_layout = get_layout(weights_.meta.layout);
  at::Tensor kp = keypoints_in.to(torch::kFloat), conf = confidence_in.to(torch::kFloat);
  if (layout != model_layout.name) {
    const auto& from = get_layout(layout);
    auto map = layout_mapping(from, model_layout);
    int found = 0;
    for (int m : map) found += m >= 0;
    SF_THROW_IF(found == 0, "solve: layout '{}' shares no keypoint with the weights' layout '{}'", layout,
                model_layout.name);
    log_info(fmt::format("solve: mapping '{}' onto '{}' ({} of {} keypoints present)", layout, model_layout.name,
                         found, model_layout.size()));
    std::vector<int64_t> idx;
    for (int m : map) idx.push_back(m < 0 ? 0 : m);
    auto index = torch::tensor(idx, torch::kLong);
    auto present = torch::tensor(std::vector<int64_t>(map.begin(), map.end()), torch::kLong) >= 0;
    kp = kp.index_select(1, index);
    conf = conf.index_select(1, index) * present.to(torch::kFloat);
  } else {
    SF_THROW_IF(kp.size(1) != model_layout.size(), "solve: layout '{}' has {} keypoints but the input has {}", layout,
                model_layout.size(), kp.size(1));
  }
  const int64_t F = kp.size(0);
  auto finite = torch::isfinite(kp).all(-1);
  auto vis = (conf > opt.min_confidence).logical_and(finite);
  kp = torch::where(vis.unsqueeze(-1), kp, torch::zeros({}, kp.options()));
  auto weight = torch::where(vis, conf, torch::zeros({}, conf.options()));
  SolveResult r;
  r.visible_count = vis.sum(1);
  const int64_t empty = (r.visible_count == 0).sum().item<int64_t>();
  if (empty > 0) log_warn(fmt::format("solve: {} of {} frames have no visible keypoint (their pose is the mean pose)",
                                      empty, F));

  auto clock = std::chrono::steady_clock::now();
  StageClock lap = [&](const char* stage) {
    const auto now = std::chrono::steady_clock::now();
    const double sec = std::chrono::duration<double>(now - clock).count();
    auto same = std::find_if(r.stage_seconds.begin(), r.stage_seconds.end(), [&](const auto& p) { return p.first == stage; });
    if (same != r.stage_seconds.end()) same->second += sec;  // a stage that runs twice (the root fit) is summed
    else r.stage_seconds.emplace_back(stage, sec);
    clock = now;
  };
  const bool from_mean_pose = opt.solver == "optim" || opt.solver == "optim-temporal";
  at::Tensor answer_kp;  // [F, K, 3] the answer's keypoints, for keypoint_error
  if (from_mean_pose) {
    solve_from_mean_pose(kp, weight, opt, r, answer_kp, lap);
  } else {
    solve_with_network(kp, vis, weight, opt, r, answer_kp, lap);
  }
  // Axis-angle poses, and how far the answer's keypoints are from the input (a per-frame check for the user: bad
  // frames, outliers; NaN where nothing is visible), in batches written into the result: the conversion's
  // workspace is one batch's, not the sequence's (docs/memory.md).
  r.poses = torch::empty({F, 3 * r.rotations.size(1)}, r.rotations.options());  // [F, 3J]
  r.keypoint_error = torch::empty({F});                                          // [F]
  for (int64_t s = 0; s < F; s += opt.batch) {
    const int64_t e = std::min(F, s + opt.batch);
    r.poses.slice(0, s, e).copy_(matrix_to_axis_angle(r.rotations.slice(0, s, e)).reshape({e - s, -1}));
    auto v = vis.slice(0, s, e).to(torch::kFloat);
    r.keypoint_error.slice(0, s, e).copy_(((answer_kp.slice(0, s, e) - kp.slice(0, s, e)).norm(2, -1) * v).sum(1) /
                                          v.sum(1));
  }
  answer_kp = at::Tensor();  // [F, K, 3], no longer needed

  torch::NoGradGuard ng;
  ForwardOptions fo;
  fo.vertices = opt.vertices;
  // Batches of opt.batch frames written into the result (no list of parts to concatenate: memory stays the
  // result's plus one batch, docs/memory.md).
  r.joints = torch::empty({F, body_.num_joints(), 3});                                     // [F, J, 3]
  if (opt.vertices) r.vertices = torch::empty({F, body_.num_vertices(), 3});               // [F, V, 3]
  for (int64_t s = 0; s < F; s += opt.batch) {
    const int64_t e = std::min(F, s + opt.batch);
    auto b = r.betas.to(device_).unsqueeze(0);  // [1, S]: one shaped rest body for the batch, not one per frame
    auto out = forward(body_, r.rotations.slice(0, s, e).to(device_), b, r.trans.slice(0, s, e).to(device_), fo);
    r.joints.slice(0, s, e).copy_(out.joints);
    if (opt.vertices) r.vertices.slice(0, s, e).copy_(out.vertices);
  }
  lap("output");
  return r;
}

void IkSolver::solve_with_network(const at::Tensor& kp, const at::Tensor& vis, const at::Tensor& weight,
                                  const SolveOptions& opt, SolveResult& r, at::Tensor& answer_kp,
                                  const StageClock& lap) const {
  const int64_t F = kp.size(0);
  // The network on batches of opt.batch frames, each batch's answer written into the result.
  r.rotations = torch::empty({F, body_.num_joints(), 3, 3});              // [F, J, 3, 3]
  r.betas_per_frame = torch::empty({F, weights_.meta.options.num_betas});  // [F, S]
  for (int64_t s = 0; s < F; s += opt.batch) {
    const int64_t e = std::min(F, s + opt.batch);
    auto [R, b] = predict(kp.slice(0, s, e).to(device_), vis.slice(0, s, e).to(device_), opt.mirror_test);
    r.rotations.slice(0, s, e).copy_(R);
    r.betas_per_frame.slice(0, s, e).copy_(b);
  }
  use_known_fingers(opt, r.rotations);
  auto fw = r.visible_count.to(torch::kFloat).unsqueeze(1);
  r.betas = (r.betas_per_frame * fw).sum(0) / fw.sum().clamp_min(1.0);
  // Each frame's root motion, the sequence's shape on those roots, then the root motion again for that shape
  // (sequence_fit.h). The shape fit needs the roots first: a turned root would otherwise be absorbed by the shape.
  const RootFitOptions rf = root_fit_options(opt);
  lap("network");
  auto root = fit_root(subset_, r.rotations, r.betas, kp, weight, rf);
  if (opt.fit_shape) {
    lap("root fit");
    r.rotations.select(1, 0).copy_(root.root);
    ShapeFitOptions sf;
    sf.prior = opt.shape_prior;
    sf.reweightings = opt.trans_iterations;
    r.betas = fit_sequence_betas(subset_, r.rotations, kp, weight, r.betas, sf);
    lap("shape fit");
    root = fit_root(subset_, r.rotations, r.betas, kp, weight, rf);
  }
  r.rotations.select(1, 0).copy_(root.root);
  r.trans = root.trans;
  lap("root fit");
  if (opt.pose_iterations > 0) {
    PoseRefineOptions pr;
    pr.iterations = opt.pose_iterations;
    pr.adaptive_prior = opt.pose_prior == 0;
    if (!pr.adaptive_prior) pr.prior = opt.pose_prior;
    pr.joints = opt.refine_hands ? body_.num_joints() : kSmplhBodyJoints;
    auto refined = refine_pose(subset_, r.rotations, r.betas, kp, weight, pr);
    r.rotations = refined.rotations;
    r.trans = refined.trans;
    r.noise_m = refined.noise_m;
    answer_kp = refined.keypoints;
  } else {
    answer_kp = torch::empty({F, kp.size(1), 3});  // [F, K, 3]
    for (int64_t s = 0; s < F; s += opt.batch) {
      const int64_t e = std::min(F, s + opt.batch);
      auto b = r.betas.to(device_).unsqueeze(0).expand({e - s, r.betas.size(0)});
      answer_kp.slice(0, s, e).copy_(subset_.forward(r.rotations.slice(0, s, e).to(device_), b).keypoints.cpu() +
                                     r.trans.slice(0, s, e).unsqueeze(1));
    }
  }
  lap("pose refinement");
  if (opt.solver == "transformer+refine") {
    OptimFitOptions o = opt.optim;
    // Near the answer already: the network's answer is the prior (the anchor; the mixture would count a pose prior
    // twice), the keypoints and the acceleration term add what a single frame lacks. No shape refit.
    o.stages = {0.0};
    o.fit_shape = false;
    o.temporal = true;
    o.fps = opt.fps;
    o.anchor_sigma_rad = opt.refine_anchor_rad;
    if (r.noise_m >= 0) o.sigma_m = std::max(r.noise_m, 0.005);
    auto f = fit_body_optim(subset_, *opt.pose_prior_gmm, r.rotations, r.betas, r.trans, kp, weight, o);
    // A refinement must not make a good answer worse: a frame whose keypoints moved away from the input beyond
    // what smoothing noise explains (the acceleration term overruling the data, e.g. across a jump in the
    // input) keeps the transformer's answer.
    auto v = vis.to(torch::kFloat);
    auto distance = [&](const at::Tensor& a) { return ((a - kp).norm(2, -1) * v).sum(1) / v.sum(1).clamp_min(1.0); };
    auto keep = distance(f.keypoints) <= opt.refine_max_error_gain * distance(answer_kp) + 0.005;
    const int64_t kept = keep.sum().item<int64_t>();
    if (kept < F)
      log_warn(fmt::format("solve: transformer+refine: {} of {} frames moved away from the keypoints and keep the "
                           "transformer's answer", F - kept, F));
    r.rotations = torch::where(keep.view({F, 1, 1, 1}), f.rotations, r.rotations);
    r.trans = torch::where(keep.view({F, 1}), f.trans, r.trans);
    answer_kp = torch::where(keep.view({F, 1, 1}), f.keypoints, answer_kp);
    lap("optim refinement");
  }
}

void IkSolver::solve_from_mean_pose(const at::Tensor& kp, const at::Tensor& weight, const SolveOptions& opt,
                                    SolveResult& r, at::Tensor& answer_kp, const StageClock& lap) const {
  const int64_t F = kp.size(0), J = body_.num_joints(), S = weights_.meta.options.num_betas;
  r.rotations = mean_pose().to(torch::kCPU, torch::kFloat).unsqueeze(0).expand({F, J, 3, 3}).contiguous();
  use_known_fingers(opt, r.rotations);
  const RootFitOptions rf = root_fit_options(opt);
  auto start_betas = torch::zeros({S});
  auto root = fit_root(subset_, r.rotations, start_betas, kp, weight, rf);
  r.rotations.select(1, 0).copy_(root.root);
  lap("root fit");
  OptimFitOptions o = opt.optim;
  o.temporal = opt.solver == "optim-temporal";
  o.fps = opt.fps;
  o.anchor_sigma_rad = 0;
  auto f = fit_body_optim(subset_, *opt.pose_prior_gmm, r.rotations, start_betas, root.trans, kp, weight, o);
  r.rotations = f.rotations;
  r.trans = f.trans;
  r.betas = f.betas;
  r.betas_per_frame = f.betas.unsqueeze(0).expand({F, S}).contiguous();
  answer_kp = f.keypoints;
  lap("optim fit");
}

}  // namespace skelformer
