#include "skelformer/fit/body_subset.h"

#include <torch/torch.h>

#include "skelformer/body/kinematics.h"
#include "skelformer/core/check.h"
#include "skelformer/core/tensor_npy.h"

namespace skelformer {

BodySubset::BodySubset(const BodyModel& m, const std::string& layout, int64_t loss_vertices) : parents_(m.parents) {
  auto it = m.keypoint_regressors.find(layout);
  if (it == m.keypoint_regressors.end()) {
    std::string have;
    for (const auto& [k, v] : m.keypoint_regressors) have += (have.empty() ? "" : ", ") + k;
    SF_THROW("body '{}' has no keypoint regressor for layout '{}' (it has: {})", m.name, layout,
             have.empty() ? "none" : have);
  }
  auto cpu = [](const at::Tensor& t) { return t.to(torch::kCPU, torch::kFloat); };
  auto kpreg = cpu(it->second.matrix);  // [K, V]
  const int64_t V = m.num_vertices();
  auto support = (kpreg.abs().sum(0) > 0).nonzero().squeeze(1);  // [Vk]
  if (loss_vertices <= 0 || loss_vertices >= V) loss_vertices = V;
  auto loss_ids = std::get<0>(torch::unique_consecutive(
      torch::linspace(0, static_cast<double>(V - 1), loss_vertices, torch::kDouble).round().to(torch::kLong)));
  loss_vertex_ids_ = loss_ids;
  auto ids = torch::cat({support, loss_ids});
  const int64_t Vk = support.size(0);
  loss_index_ = torch::arange(Vk, Vk + loss_ids.size(0), torch::kLong);

  auto v_template = cpu(m.v_template), shapedirs = cpu(m.shapedirs), Jreg = cpu(m.J_regressor);
  joint_template_ = torch::matmul(Jreg, v_template);                              // [J, 3]
  joint_dirs_ = torch::einsum("jv,vcs->jcs", {Jreg, shapedirs});                   // [J, 3, S]
  v_template_ = v_template.index_select(0, ids);
  shapedirs_ = shapedirs.index_select(0, ids);
  if (m.has_pose_correctives()) {
    auto posedirs = cpu(m.posedirs);
    posedirs_ = posedirs.index_select(0, ids).reshape({ids.size(0) * 3, posedirs.size(2)});
  }
  weights_ = cpu(m.weights).index_select(0, ids);
  kpreg_ = kpreg.index_select(1, support);
}

void BodySubset::to(at::Device d) {
  for (at::Tensor* t : {&joint_template_, &joint_dirs_, &v_template_, &shapedirs_, &posedirs_, &weights_, &kpreg_,
                        &loss_index_})
    if (t->defined()) *t = t->to(d);
}

KeypointSkinning BodySubset::keypoint_skinning(const at::Tensor& betas_in) const {
  const int64_t S = joint_dirs_.size(2), Vk = kpreg_.size(1);
  auto betas = betas_in.to(joint_template_.device(), torch::kFloat).flatten();
  SF_THROW_IF(betas.size(0) > S, "BodySubset: betas must have <= {} values, got {}", S, betas.size(0));
  if (betas.size(0) < S) betas = torch::cat({betas, torch::zeros({S - betas.size(0)}, betas.options())});
  KeypointSkinning ks;
  ks.rest_joints = joint_template_ + torch::matmul(joint_dirs_, betas);                                // [J, 3]
  auto v = v_template_.slice(0, 0, Vk) + torch::matmul(shapedirs_.slice(0, 0, Vk), betas);             // [Vk, 3]
  auto rw = kpreg_.unsqueeze(-1) * weights_.slice(0, 0, Vk).unsqueeze(0);                              // [K, Vk, J]
  ks.parts = torch::einsum("kvj,vc->kjc", {rw, v});
  ks.amount = rw.sum(1);
  return ks;
}

BodySubsetOutput BodySubset::forward_one_shape(const at::Tensor& rotations, const at::Tensor& betas,
                                               const KeypointSkinning& skin) const {
  const int64_t B = rotations.size(0), J = num_joints(), K = skin.amount.size(0);
  SF_THROW_IF(rotations.dim() != 4 || rotations.size(1) != J, "BodySubset: rotations must be [B, {}, 3, 3], got {}",
              J, shape_string(rotations.sizes()));
  if (has_pose_correctives()) {
    auto b = betas.to(rotations.options()).flatten().unsqueeze(0).expand({B, betas.numel()});
    auto out = forward(rotations, b);
    out.vertices = at::Tensor();
    return out;
  }
  const auto dtype = rotations.scalar_type();
  auto rest = skin.rest_joints.to(dtype);                                               // [J, 3]
  auto G = forward_kinematics(parents_, rotations, rest.unsqueeze(0).expand({B, J, 3}));  // [B, J, 4, 4]
  auto Grot = G.slice(2, 0, 3).slice(3, 0, 3);                                          // [B, J, 3, 3]
  auto Gt = G.slice(2, 0, 3).select(3, 3);                                              // [B, J, 3]
  auto offset = Gt - torch::matmul(Grot, rest.unsqueeze(-1)).squeeze(-1);               // [B, J, 3]
  // kp[b, k, r] = sum_(j, c) Grot[b, j, r, c] parts[k, j, c] + sum_j amount[k, j] offset[b, j, r]
  auto rot_part = torch::matmul(Grot.permute({0, 2, 1, 3}).reshape({B, 3, J * 3}),
                                skin.parts.to(dtype).reshape({K, J * 3}).t());          // [B, 3, K]
  auto shift_part = torch::matmul(offset.transpose(1, 2), skin.amount.to(dtype).t());  // [B, 3, K]
  BodySubsetOutput out;
  out.joints = Gt;
  out.keypoints = (rot_part + shift_part).transpose(1, 2);                              // [B, K, 3]
  out.global_rotations = Grot;
  return out;
}

BodySubsetOutput BodySubset::forward(const at::Tensor& rotations, const at::Tensor& betas_in) const {
  const int64_t B = rotations.size(0), J = num_joints(), S = joint_dirs_.size(2);
  SF_THROW_IF(rotations.dim() != 4 || rotations.size(1) != J, "BodySubset: rotations must be [B, {}, 3, 3], got {}",
              J, shape_string(rotations.sizes()));
  auto opts = rotations.options();
  auto betas = betas_in.to(opts);
  SF_THROW_IF(betas.dim() != 2 || betas.size(0) != B || betas.size(1) > S,
              "BodySubset: betas must be [B, <= {}], got {}", S, shape_string(betas.sizes()));
  if (betas.size(1) < S) betas = torch::cat({betas, torch::zeros({B, S - betas.size(1)}, opts)}, 1);
  auto cast = [&](const at::Tensor& t) { return t.to(opts.dtype()); };

  auto rest = cast(joint_template_).unsqueeze(0) + torch::einsum("jcs,bs->bjc", {cast(joint_dirs_), betas});
  auto G = forward_kinematics(parents_, rotations, rest);                  // [B, J, 4, 4]
  auto Grot = G.slice(2, 0, 3).slice(3, 0, 3);                             // [B, J, 3, 3]
  auto Gt = G.slice(2, 0, 3).select(3, 3);                                 // [B, J, 3]
  // Skinning transforms relative to the rest pose: x -> Grot (x - rest) + Gt.
  auto offset = Gt - torch::matmul(Grot, rest.unsqueeze(-1)).squeeze(-1);   // [B, J, 3]
  auto A = torch::cat({Grot.reshape({B, J, 9}), offset}, -1);              // [B, J, 12]

  auto v = cast(v_template_).unsqueeze(0) + torch::einsum("vcs,bs->bvc", {cast(shapedirs_), betas});  // [B, Vs, 3]
  if (posedirs_.defined()) {
    auto feat = (rotations.slice(1, 1) - torch::eye(3, opts)).reshape({B, -1});  // [B, 9(J-1)]
    v = v + torch::matmul(feat, cast(posedirs_).t()).view({B, -1, 3});
  }
  auto T = torch::matmul(cast(weights_), A);                               // [B, Vs, 12]
  auto Tr = T.slice(2, 0, 9).view({B, -1, 3, 3});
  auto posed = torch::matmul(Tr, v.unsqueeze(-1)).squeeze(-1) + T.slice(2, 9, 12);  // [B, Vs, 3]
  const int64_t Vk = kpreg_.size(1);
  BodySubsetOutput out;
  out.joints = Gt;
  out.keypoints = torch::matmul(cast(kpreg_), posed.slice(1, 0, Vk));
  out.vertices = posed.index_select(1, loss_index_);
  out.global_rotations = Grot;
  return out;
}

}  // namespace skelformer
