#include "skelformer/train/evaluation.h"

#include <torch/torch.h>

#include <cmath>
#include <iterator>

#include "skelformer/body/body.h"
#include "skelformer/core/log.h"
#include "skelformer/geometry/metrics.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/keypoints/layout.h"
#include "skelformer/train/pose_statistics.h"

namespace skelformer {

EvalMetrics evaluate_solver(const IkSolver& solver, const std::vector<PoseClip>& clips, const EvalOptions& opt) {
  torch::NoGradGuard ng;
  const auto& body = solver.body();
  const std::string layout = solver.meta().layout;
  const int64_t S = solver.meta().options.num_betas;
  auto rest = rest_joints(body, torch::zeros({1, body.num_betas()}, body.v_template.options()))
                  .squeeze(0).to(torch::kCPU, torch::kFloat);
  torch::manual_seed(opt.seed);
  EvalMetrics m;
  // Keypoints missing in every frame (hide_part), and the body vertices (largest skinning weight on joints 0-21).
  const auto& kp_names = body.keypoint_regressors.at(layout).names;
  auto shown = torch::ones({static_cast<int64_t>(kp_names.size())}, torch::kBool);
  if (!opt.hide_part.empty())
    for (int k : body_part_keypoints(kp_names, opt.hide_part)) shown[k] = false;
  const auto vertex_joint = std::get<1>(body.weights.max(1)).cpu();  // [V] the joint of largest weight
  auto body_vertex = vertex_joint.lt(22);
  auto body_vertex_f = body_vertex.to(torch::kDouble);
  const double n_body_vertices = body_vertex_f.sum().item<double>();
  // Body regions by the vertex's joint (SMPL+H order): region r's vertices are region_mask[r] [V].
  const std::pair<const char*, std::vector<int64_t>> regions[] = {
      {"torso", {0, 3, 6, 9, 13, 14}}, {"head", {12, 15}}, {"arms", {16, 17, 18, 19}}, {"hands", {20, 21}},
      {"legs", {1, 2, 4, 5, 7, 8, 10, 11}}};
  std::vector<at::Tensor> region_mask;
  std::vector<double> region_count, region_sum(std::size(regions), 0.0);
  for (const auto& [name, joints] : regions) {
    region_mask.push_back(torch::isin(vertex_joint, torch::tensor(joints)).to(torch::kDouble));
    region_count.push_back(std::max(1.0, region_mask.back().sum().item<double>()));
  }
  double svb = 0, spa = 0;
  double sj = 0, sv = 0, sr = 0, sb = 0, sv_pose = 0, sv_shape = 0, st = 0, sn = 0;
  int64_t noise_clips = 0;
  at::Tensor per_joint, per_joint_mean_pose;
  auto mean_pose = solver.mean_pose().to(torch::kCPU, torch::kFloat);
  Progress progress("evaluate", static_cast<int64_t>(clips.size()), "clips");
  for (const auto& c : clips) {
    auto R = c.rotations.clone();
    auto T = c.trans.clone();
    if (opt.max_frames_per_clip > 0 && R.size(0) > opt.max_frames_per_clip) {
      auto keep = torch::linspace(0, R.size(0) - 1, opt.max_frames_per_clip).round().to(torch::kLong);
      R = R.index_select(0, keep), T = T.index_select(0, keep);
    }
    const int64_t F = R.size(0);
    if (!c.has_hands && !opt.recorded_hands) R.slice(1, 22, 52).copy_(random_hand_poses(F, rest));
    auto betas = torch::randn({1, S}).expand({F, S}).contiguous();
    // Ground truth and corrupted keypoints in chunks.
    std::vector<at::Tensor> gt_j, gt_v, inputs, confs;
    for (int64_t s = 0; s < F; s += 256) {
      const int64_t e = std::min(F, s + 256);
      auto out = forward(body, R.slice(0, s, e).to(body.device()), betas.slice(0, s, e).to(body.device()),
                         T.slice(0, s, e).to(body.device()));
      auto kp = regress_keypoints(body, layout, out.vertices).cpu();
      gt_j.push_back(out.joints.cpu());
      gt_v.push_back(out.vertices.cpu());
      auto vis = (torch::rand({e - s, kp.size(1)}) >= opt.occlusion).logical_and(shown.unsqueeze(0));
      auto noisy = kp + torch::randn_like(kp) * opt.noise_m;
      inputs.push_back(torch::where(vis.unsqueeze(-1), noisy, torch::full({}, NAN)));
      confs.push_back(vis.to(torch::kFloat));
    }
    SolveOptions so = opt.solve;
    so.vertices = true;
    auto r = solver.solve(torch::cat(inputs), torch::cat(confs), layout, so);
    auto GJ = torch::cat(gt_j), GV = torch::cat(gt_v);
    sj += mpjpe_per_sample(r.joints, GJ).sum().item<double>();
    auto vertex_error = point_errors(r.vertices, GV);  // [F, V] float64
    sv += vertex_error.mean(1).sum().item<double>();
    spa += pa_mpjpe_per_sample(r.vertices, GV).sum().item<double>();
    svb += (vertex_error * body_vertex_f).sum().item<double>() / n_body_vertices;
    for (size_t i = 0; i < region_mask.size(); ++i)
      region_sum[i] += (vertex_error * region_mask[i]).sum().item<double>() / region_count[i];
    auto g = geodesic_distance(r.rotations, R);
    sr += g.mean(1).sum().item<double>();
    sb += g.slice(1, 0, 22).mean(1).sum().item<double>();
    // Error breakdown: one part of the answer at a time, the rest from the ground truth.
    auto betas_pred = r.betas.unsqueeze(0).expand({F, S});
    for (int64_t s = 0; s < F; s += 256) {
      const int64_t e = std::min(F, s + 256);
      auto dev = [&](const at::Tensor& x) { return x.slice(0, s, e).to(body.device()); };
      auto gv = GV.slice(0, s, e);
      auto pose_only = forward(body, dev(r.rotations), dev(betas), dev(T)).vertices.cpu();
      auto shape_only = forward(body, dev(R), dev(betas_pred), dev(T)).vertices.cpu();
      sv_pose += point_errors(pose_only, gv).mean(1).sum().item<double>();
      sv_shape += point_errors(shape_only, gv).mean(1).sum().item<double>();
    }
    st += (r.trans - T).norm(2, -1).sum().item<double>();
    if (r.noise_m >= 0) sn += r.noise_m, ++noise_clips;
    per_joint = per_joint.defined() ? per_joint + g.sum(0).to(torch::kDouble) : g.sum(0).to(torch::kDouble);
    auto gm = geodesic_distance(mean_pose.unsqueeze(0).expand_as(R), R).sum(0).to(torch::kDouble);
    per_joint_mean_pose = per_joint_mean_pose.defined() ? per_joint_mean_pose + gm : gm;
    m.frames += F;
    ++m.clips;
    progress.advance();
  }
  progress.finish();
  if (m.frames > 0) {
    m.mpjpe_mm = 1000.0 * sj / m.frames;
    m.mpvpe_mm = 1000.0 * sv / m.frames;
    m.mpvpe_body_mm = 1000.0 * svb / m.frames;
    m.pa_mpvpe_mm = 1000.0 * spa / m.frames;
    m.mpvpe_pose_only_mm = 1000.0 * sv_pose / m.frames;
    m.mpvpe_shape_only_mm = 1000.0 * sv_shape / m.frames;
    m.trans_error_mm = 1000.0 * st / m.frames;
    for (size_t i = 0; i < std::size(regions); ++i)
      m.region_mpvpe_mm.emplace_back(regions[i].first, 1000.0 * region_sum[i] / m.frames);
    if (noise_clips > 0) m.noise_estimate_mm = 1000.0 * sn / noise_clips;
    m.rotation_error_deg = 180.0 / M_PI * sr / m.frames;
    m.body_rotation_error_deg = 180.0 / M_PI * sb / m.frames;
    auto pj = (per_joint * (180.0 / M_PI / m.frames)).contiguous();
    m.joint_rotation_error_deg.assign(pj.data_ptr<double>(), pj.data_ptr<double>() + pj.numel());
    auto pm = (per_joint_mean_pose * (180.0 / M_PI / m.frames)).contiguous();
    m.mean_pose_joint_rotation_error_deg.assign(pm.data_ptr<double>(), pm.data_ptr<double>() + pm.numel());
  }
  return m;
}

}  // namespace skelformer
