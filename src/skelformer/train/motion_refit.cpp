#include "skelformer/train/motion_refit.h"

#include <torch/torch.h>

#include <algorithm>
#include <vector>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/ik/mirroring.h"

namespace skelformer {
namespace {

// rotations [F, J, 3, 3], betas [S] (or [1, S]), trans [F, 3] -> keypoints [F, K, 3] float32 on the CPU, in
// slices of 256 frames that bound the vertex memory.
at::Tensor body_keypoints(const BodyModel& body, const std::string& layout, const at::Tensor& rotations,
                          const at::Tensor& betas, const at::Tensor& trans) {
  auto dev = [&](const at::Tensor& x) { return x.to(body.device(), body.v_template.scalar_type()); };
  auto b1 = dev(betas.reshape({1, -1}));
  std::vector<at::Tensor> kp;
  const int64_t F = rotations.size(0);
  for (int64_t a = 0; a < F; a += 256) {
    const int64_t b = std::min(F, a + 256);
    auto out = forward(body, dev(rotations.slice(0, a, b)), b1.expand({b - a, -1}), dev(trans.slice(0, a, b)));
    kp.push_back(regress_keypoints(body, layout, out.vertices).to(torch::kCPU, torch::kFloat));
  }
  return torch::cat(kp);
}

}  // namespace

RefitResult refit_clip(const IkSolver& solver, const PoseClip& clip, const RefitOptions& opt) {
  torch::NoGradGuard ng;
  SF_THROW_IF(!clip.rotations.defined() || clip.rotations.dim() != 4 || clip.rotations.size(1) != 52,
              "refit {}: rotations must be [F, 52, 3, 3]", clip.name);
  SF_THROW_IF(!clip.trans.defined() || clip.trans.dim() != 2 || clip.trans.size(0) != clip.rotations.size(0),
              "refit {}: trans must be [F, 3] with the rotations' F", clip.name);
  SF_THROW_IF(opt.pose_iterations < 0, "refit: pose_iterations must be >= 0");
  const auto& body = solver.body();
  const std::string& layout = solver.meta().layout;
  auto R0 = clip.rotations.to(torch::kFloat);
  auto keypoints = body_keypoints(body, layout, R0, torch::zeros({body.num_betas()}), clip.trans);
  SolveOptions so;
  so.pose_iterations = opt.pose_iterations;
  so.pose_prior = opt.pose_prior;
  so.mirror_test = opt.mirror_test;
  // The fingers keep the clip's rotations, in the fits too: the keypoints of a clip without finger motion show
  // rest hands, and the network's guess there is no capture.
  so.finger_rotations = R0.slice(1, kSmplhBodyJoints);
  auto r = solver.solve(keypoints, torch::ones({keypoints.size(0), keypoints.size(1)}), layout, so);
  RefitResult out;
  out.rotations = r.rotations.to(torch::kCPU, torch::kFloat).contiguous();
  out.trans = r.trans.to(torch::kCPU, torch::kFloat);
  out.betas = r.betas.to(torch::kCPU, torch::kFloat);
  // The answer's keypoints (its rotations, shape and translation) against the clip's.
  auto k = body_keypoints(body, layout, out.rotations, out.betas, out.trans);
  out.keypoint_error = (k - keypoints).norm(2, -1).mean(1);
  out.joint_change = geodesic_distance(out.rotations, R0);
  return out;
}

}  // namespace skelformer
