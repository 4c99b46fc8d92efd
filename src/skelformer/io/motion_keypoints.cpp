#include "skelformer/io/motion_keypoints.h"

#include <torch/torch.h>

#include <algorithm>

#include "skelformer/body/body.h"

namespace skelformer {

Keypoints3D motion_keypoints(const MotionSequence& motion, const BodyModel& body, const std::string& layout) {
  torch::NoGradGuard ng;
  motion.validate("motion_keypoints");
  const int64_t F = motion.num_frames();
  auto dev = [&](const at::Tensor& x) { return x.to(body.device(), body.v_template.scalar_type()); };
  auto betas = motion.betas.numel() > 0 ? pad_betas(body, dev(motion.betas).reshape({1, -1}), "motion_keypoints")
                                        : torch::zeros({1, body.num_betas()}, body.v_template.options());
  std::vector<at::Tensor> parts;
  for (int64_t s = 0; s < F; s += 256) {  // bounds the vertex memory
    const int64_t e = std::min(F, s + 256);
    auto out = forward_axis_angle(body, dev(motion.poses.slice(0, s, e)), betas, dev(motion.trans.slice(0, s, e)));
    parts.push_back(regress_keypoints(body, layout, out.vertices).to(torch::kCPU, torch::kFloat));
  }
  auto kp = F > 0 ? torch::cat(parts).contiguous() : torch::zeros({0, 0, 3});
  Keypoints3D k;
  k.layout = layout;
  k.fps = motion.fps;
  k.frames = F;
  k.num_keypoints = kp.size(1);
  k.keypoints.assign(kp.data_ptr<float>(), kp.data_ptr<float>() + kp.numel());
  k.confidence.assign(static_cast<size_t>(F * k.num_keypoints), 1.0f);
  return k;
}

}  // namespace skelformer
