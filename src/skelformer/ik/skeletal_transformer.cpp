#include "skelformer/ik/skeletal_transformer.h"

#include <torch/torch.h>

#include <ATen/Parallel.h>

#include <algorithm>
#include <deque>

#include "skelformer/core/batch_parallel.h"
#include "skelformer/core/blas_threads.h"
#include "skelformer/core/check.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/ik/canonical_frame.h"

namespace skelformer {

at::Tensor kinematic_distances(const std::vector<int64_t>& parents) {
  const int64_t J = static_cast<int64_t>(parents.size());
  std::vector<std::vector<int64_t>> adj(J);
  for (int64_t j = 0; j < J; ++j) {
    if (parents[j] < 0) continue;
    SF_THROW_IF(parents[j] >= j, "kinematic tree: parent of joint {} is {} (parents must precede)", j, parents[j]);
    adj[j].push_back(parents[j]);
    adj[parents[j]].push_back(j);
  }
  auto d = torch::full({J, J}, J, torch::kLong);
  auto a = d.accessor<int64_t, 2>();
  for (int64_t s = 0; s < J; ++s) {
    std::deque<int64_t> queue{s};
    a[s][s] = 0;
    while (!queue.empty()) {
      int64_t u = queue.front();
      queue.pop_front();
      for (int64_t v : adj[u])
        if (a[s][v] > a[s][u] + 1) {
          a[s][v] = a[s][u] + 1;
          queue.push_back(v);
        }
    }
  }
  return d;
}

at::Tensor kinematic_attention_bias(const std::vector<int64_t>& parents, int d) {
  if (d <= 0) return {};
  auto dist = kinematic_distances(parents);
  return torch::where(dist < d, torch::zeros({}, torch::kFloat), torch::full({}, kBlockedLogit, torch::kFloat));
}

SkelFormerImpl::SkelFormerImpl(const SkelFormerOptions& o, const std::vector<int64_t>& p)
    : options(o), parents(p) {
  o.validate("SkelFormer options");
  SF_THROW_IF(static_cast<int64_t>(p.size()) != o.num_joints,
              "SkelFormer: the skeleton has {} joints but the options say num_joints = {}", p.size(), o.num_joints);
  SF_THROW_IF(o.global_rotations && (p.empty() || p[0] != -1),
              "SkelFormer: global_rotations needs a tree whose joint 0 is the root");
  for (size_t j = 1; o.global_rotations && j < p.size(); ++j)
    SF_THROW_IF(p[j] < 0 || p[j] >= static_cast<int64_t>(j), "SkelFormer: parent of joint {} is {} (must precede)",
                j, p[j]);
  const int64_t E = o.hidden;
  keypoint_id = register_module("keypoint_id", torch::nn::Embedding(o.num_keypoints, o.id_embedding));
  input_embed = register_module("input_embed", torch::nn::Linear(3 + o.id_embedding, E));
  encoder = register_module("encoder", torch::nn::ModuleList());
  for (int i = 0; i < o.encoder_blocks; ++i) encoder->push_back(EncoderBlock(E, o.heads, o.ffn, o.dropout));
  joint_query = register_module("joint_query", torch::nn::Embedding(o.num_joints, o.id_embedding));
  query_embed = register_module("query_embed", torch::nn::Linear(o.id_embedding, E));
  pose_decoder = register_module("pose_decoder", torch::nn::ModuleList());
  for (int i = 0; i < o.pose_blocks; ++i)
    pose_decoder->push_back(DecoderBlock(E, o.heads, o.ffn, o.dropout, /*self_attention=*/true,
                                         o.per_joint_ffn ? o.num_joints : 0));
  if (o.per_joint_head)
    joint_head = register_module("joint_head", GroupedResidualHead(o.num_joints, E, o.head_hidden, o.head_blocks, 9));
  else
    pose_head = register_module("pose_head", ResidualHead(E, o.head_hidden, o.head_blocks, 9));
  shape_query = register_parameter("shape_query", torch::randn({1, E}) * 0.02);
  shape_decoder = register_module("shape_decoder", torch::nn::ModuleList());
  for (int i = 0; i < o.shape_blocks; ++i)
    shape_decoder->push_back(DecoderBlock(E, o.heads, o.ffn, o.dropout, /*self_attention=*/false));
  shape_head = register_module("shape_head", ResidualHead(E, o.head_hidden, o.head_blocks, o.num_betas));
  // Zero output layers: the untrained model predicts the mean pose and the mean shape.
  {
    torch::NoGradGuard ng;
    if (joint_head) {
      joint_head->w_out.zero_();
      joint_head->b_out.zero_();
    } else {
      pose_head->output->weight.zero_();
      pose_head->output->bias.zero_();
    }
    shape_head->output->weight.zero_();
    shape_head->output->bias.zero_();
  }
  mean_pose = register_buffer("mean_pose", torch::eye(3).expand({o.num_joints, 3, 3}).clone());
  auto bias = kinematic_attention_bias(p, o.kinematic_distance);
  self_bias = register_buffer("self_bias", bias.defined() ? bias : torch::zeros({0}));
  frame_template = register_buffer("frame_template", torch::zeros({o.num_keypoints, 3}));
  frame_weights = register_buffer("frame_weights", torch::zeros({o.num_keypoints}));
}

void SkelFormerImpl::set_canonical_frame(const at::Tensor& rest, const at::Tensor& weights) {
  SF_THROW_IF(rest.dim() != 2 || rest.size(0) != options.num_keypoints || rest.size(1) != 3,
              "SkelFormer: canonical-frame template must be [{}, 3]", options.num_keypoints);
  SF_THROW_IF(weights.dim() != 1 || weights.size(0) != options.num_keypoints,
              "SkelFormer: canonical-frame weights must be [{}]", options.num_keypoints);
  torch::NoGradGuard ng;
  frame_template.copy_(rest.to(frame_template.device(), frame_template.scalar_type()));
  frame_weights.copy_(weights.to(frame_weights.device(), frame_weights.scalar_type()));
}

void SkelFormerImpl::set_mean_pose(const at::Tensor& m) {
  SF_THROW_IF(m.dim() != 3 || m.size(0) != options.num_joints || m.size(1) != 3 || m.size(2) != 3,
              "SkelFormer: mean pose must be [{}, 3, 3]", options.num_joints);
  torch::NoGradGuard ng;
  mean_pose.copy_(m.to(mean_pose.device(), mean_pose.scalar_type()));
}

int64_t SkelFormerImpl::num_parameters() const {
  int64_t n = 0;
  for (const auto& p : parameters()) n += p.numel();
  return n;
}

SkelFormerOutput SkelFormerImpl::forward(const at::Tensor& keypoints, const at::Tensor& visible) {
  TORCH_CHECK(keypoints.dim() == 3 && keypoints.size(1) == options.num_keypoints && keypoints.size(2) == 3,
              "SkelFormer: keypoints must be [B, ", options.num_keypoints, ", 3], got ", keypoints.sizes());
  TORCH_CHECK(visible.dim() == 2 && visible.size(0) == keypoints.size(0) && visible.size(1) == keypoints.size(1),
              "SkelFormer: visible must be [B, K] matching the keypoints, got ", visible.sizes());
  const int64_t B = keypoints.size(0), K = options.num_keypoints, J = options.num_joints;
  auto vis = visible.to(torch::kBool);
  auto w = vis.to(keypoints.dtype()).unsqueeze(-1);                     // [B, K, 1]
  auto kp = torch::where(vis.unsqueeze(-1), keypoints, torch::zeros({}, keypoints.options()));
  at::Tensor frame;                                                     // [B, 3, 3] world_from_canonical
  if (options.canonical_frame) {
    auto f = estimate_canonical_frame(kp, vis, frame_template, frame_weights);
    frame = f.rotation.to(kp.dtype());
    kp = torch::matmul(kp - f.centre.to(kp.dtype()), frame) * w;        // rows: (p - c)^T F = (F^T (p - c))^T
  } else {
    auto centre = (kp * w).sum(1, true) / w.sum(1, true).clamp_min(1.0);  // [B, 1, 3]
    kp = (kp - centre) * w;
  }
  auto hidden_mask = vis.logical_not();                                 // [B, K] true = masked key
  auto ids = keypoint_id->weight.unsqueeze(0).expand({B, K, options.id_embedding});
  auto x = input_embed(torch::cat({kp, ids}, -1));                      // [B, K, E]
  for (const auto& m : *encoder) x = m->as<EncoderBlock>()->forward(x, hidden_mask);

  auto q = query_embed(joint_query->weight).unsqueeze(0).expand({B, J, options.hidden});
  at::Tensor bias = self_bias.numel() > 0 ? self_bias : at::Tensor();
  for (const auto& m : *pose_decoder) q = m->as<DecoderBlock>()->forward(q, x, hidden_mask, bias);
  auto M = (joint_head ? joint_head(q) : pose_head(q)).view({B, J, 3, 3}) + torch::eye(3, q.options());
  auto delta = svd_orthogonalize(M);
  at::Tensor rotations;
  if (options.global_rotations) {
    // G_j = G_m,j dG_j with the mean pose's rotations in the body frame G_m (chained from Theta_m); local
    // rotations follow from the tree: Theta_0 = G_0, Theta_j = G_parent(j)^T G_j.
    auto mp = mean_pose.to(delta.dtype());
    std::vector<at::Tensor> gm(J);
    for (int64_t j = 0; j < J; ++j) gm[j] = parents[j] < 0 ? mp[j] : torch::matmul(gm[parents[j]], mp[j]);
    auto G = torch::matmul(torch::stack(gm).unsqueeze(0), delta);  // [B, J, 3, 3]
    auto parent_index = torch::tensor(std::vector<int64_t>(parents.begin() + 1, parents.end()), torch::kLong)
                            .to(G.device());
    auto local = torch::matmul(G.index_select(1, parent_index).transpose(-1, -2), G.slice(1, 1));
    rotations = torch::cat({G.slice(1, 0, 1), local}, 1);
  } else {
    rotations = torch::matmul(mean_pose.to(delta.dtype()), delta);
  }
  if (frame.defined()) {
    auto root = torch::matmul(frame, rotations.select(1, 0)).unsqueeze(1);
    rotations = torch::cat({root, rotations.slice(1, 1)}, 1);
  }

  auto s = shape_query.unsqueeze(0).expand({B, 1, options.hidden});
  for (const auto& m : *shape_decoder) s = m->as<DecoderBlock>()->forward(s, x, hidden_mask, at::Tensor());
  auto betas = shape_head(s.squeeze(1));
  return {rotations, betas};
}

SkelFormer grow_per_joint(SkelFormer& src, const SkelFormerOptions& target) {
  const auto& so = src->options;
  auto same = target;
  same.per_joint_head = so.per_joint_head;
  same.per_joint_ffn = so.per_joint_ffn;
  same.preset = so.preset;
  SF_THROW_IF(same.to_json() != so.to_json(), "grow_per_joint: the options differ in more than the per-joint switches "
              "({} vs {})", so.to_json(), target.to_json());
  SF_THROW_IF((so.per_joint_head && !target.per_joint_head) || (so.per_joint_ffn && !target.per_joint_ffn),
              "grow_per_joint: per-joint layers can be added, not removed");
  SkelFormer grown(target, src->parents);
  grown->to(src->mean_pose.device());
  torch::NoGradGuard ng;
  auto from = src->named_parameters();
  for (auto& p : grown->named_parameters()) {
    const auto* s = from.find(p.key());
    if (s != nullptr) p.value().copy_(*s);  // grouped layers have other names and are filled below
  }
  auto from_b = src->named_buffers();
  for (auto& b : grown->named_buffers()) b.value().copy_(from_b[b.key()]);
  if (!so.per_joint_head && target.per_joint_head) grown->joint_head->copy_from_shared(*src->pose_head);
  if (!so.per_joint_ffn && target.per_joint_ffn)
    for (size_t i = 0; i < grown->pose_decoder->size(); ++i)
      grown->pose_decoder[i]->as<DecoderBlock>()->grouped_ffn->copy_from_shared(
          *src->pose_decoder[i]->as<DecoderBlock>()->ffn);
  return grown;
}

SkelFormerOutput infer(SkelFormer& model, const at::Tensor& kp, const at::Tensor& vis) {
  torch::NoGradGuard ng;
  if (!kp.device().is_cpu()) return model->forward(kp, vis);
  // Single-threaded BLAS also for batches too small to split: the products are tiny, and OpenBLAS's pool
  // spinning against the OpenMP threads made batch 1 run at 30-80 instead of ~1,000 frames/s on two threads.
  BlasThreadsGuard blas(1);
  // Each thread runs its part in chunks of at most kInferChunk frames: the chunk's activations (a few MB)
  // stay in cache and below the allocator's mmap threshold (core/allocator.h), where one pass over 1,024
  // frames made 20-40 MB temporaries that were mapped, zero-filled by page faults and unmapped per operator.
  constexpr int64_t kInferChunk = 128;  // 32, 64 and 256 were no faster on the 2-core machine
  auto run = [&](int64_t s, int64_t e) {
    if (e - s <= kInferChunk) return model->forward(kp.slice(0, s, e), vis.slice(0, s, e));
    std::vector<at::Tensor> R, b;
    for (int64_t c = s; c < e; c += kInferChunk) {
      const int64_t ce = std::min(e, c + kInferChunk);
      auto out = model->forward(kp.slice(0, c, ce), vis.slice(0, c, ce));
      R.push_back(out.rotations), b.push_back(out.betas);
    }
    return SkelFormerOutput{torch::cat(R), torch::cat(b)};
  };
  std::vector<SkelFormerOutput> parts(std::max(1, at::get_num_threads()));
  const int64_t n = for_each_batch_part(kp.size(0), 64, [&](int64_t i, int64_t s, int64_t e) {
    torch::NoGradGuard thread_ng;  // grad mode is per thread
    parts[i] = run(s, e);
  });
  if (n == 0) return run(0, kp.size(0));
  std::vector<at::Tensor> R, b;
  for (auto& p : parts)
    if (p.rotations.defined()) R.push_back(p.rotations), b.push_back(p.betas);
  return {torch::cat(R), torch::cat(b)};
}

int64_t skelformer_macs_per_frame(const SkelFormerOptions& o) {
  const int64_t K = o.num_keypoints, J = o.num_joints, E = o.hidden, F = o.ffn, H = o.head_hidden;
  auto attn = [&](int64_t lq, int64_t lk) { return lq * E * E + 2 * lk * E * E + 2 * lq * lk * E + lq * E * E; };
  auto ffn = [&](int64_t l) { return 2 * l * E * F; };
  auto head = [&](int64_t l, int64_t out) { return l * (E * H + 2 * o.head_blocks * H * H + H * out); };
  int64_t macs = K * (3 + o.id_embedding) * E;                               // input embedding
  macs += o.encoder_blocks * (attn(K, K) + ffn(K));                         // joint encoder
  macs += J * o.id_embedding * E;                                           // query embedding
  macs += o.pose_blocks * (attn(J, J) + attn(J, K) + ffn(J));               // pose decoder
  macs += head(J, 9) + J * 27;                                              // pose head + Theta_m dTheta
  macs += o.shape_blocks * (attn(1, K) + ffn(1)) + head(1, o.num_betas);    // shape decoder + head
  return macs;
}

}  // namespace skelformer
