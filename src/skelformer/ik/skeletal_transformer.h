// The skeletal transformer (paper Sec. 3.2, Fig. 2): 3D keypoints -> SMPL+H local joint rotations and betas.
//
//   keypoints [B, K, 3] (metres, any frame; with options.canonical_frame they are moved into the torso's frame
//             first and the root rotation is composed back (canonical_frame.h), otherwise centred on the mean of
//             the visible keypoints)
//   visible   [B, K] bool (false = occluded / missing: the keypoint's value is ignored and masked out of every
//             attention as a key)
//   -> rotations [B, J, 3, 3] local (parent_from_joint; joint 0 in the keypoints' frame), betas [B, S]
//
// Joint encoder:  x_k = Linear([p_k - c, id_k]) with a learned joint-ID embedding id_k; encoder blocks with
//                 occlusion key-masking -> skeletal tokens.
// Pose decoder:   J learned joint queries (ID embedding -> Linear); blocks of self-attention limited to joints at
//                 kinematic-tree distance < d (d = options.kinematic_distance, 0 = unlimited), cross-attention to
//                 the tokens under the occlusion mask, FFN; a residual head shared by all joints (or, with
//                 options.per_joint_head, one per joint) gives M = I + head(x) [3, 3], and
//                 dTheta = svd_orthogonalize(M) (Eq. 1).
// Rotation normalisation (Sec. 3.4): Theta = Theta_m dTheta with the mean pose Theta_m (buffer `mean_pose`).
// Shape decoder:  one learned query, cross-attention + FFN blocks only, residual head -> betas.
//
// Tensors are batch first throughout (see attention.h for why not LibTorch's MultiheadAttention).
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/embedding.h>
#include <torch/nn/modules/linear.h>

#include <cstdint>
#include <vector>

#include "skelformer/ik/attention.h"
#include "skelformer/runtime/skelformer_options.h"

namespace skelformer {

/// Kinematic-tree distance (number of edges) between every pair of joints: parents [J] -> [J, J] int64.
at::Tensor kinematic_distances(const std::vector<int64_t>& parents);
/// Self-attention bias of the pose decoder: [J, J] float, 0 where distance < d, kBlockedLogit elsewhere.
/// d = 0 gives an undefined tensor (no limit).
at::Tensor kinematic_attention_bias(const std::vector<int64_t>& parents, int d);

struct SkelFormerOutput {
  at::Tensor rotations;  // [B, J, 3, 3] local rotations Theta = Theta_m dTheta
  at::Tensor betas;      // [B, S]
};

class SkelFormerImpl : public torch::nn::Module {
 public:
  /// `parents` [J] is the output skeleton's kintree (for the attention mask); its size must be num_joints.
  SkelFormerImpl(const SkelFormerOptions& options, const std::vector<int64_t>& parents);

  SkelFormerOutput forward(const at::Tensor& keypoints, const at::Tensor& visible);

  /// Sets Theta_m: [J, 3, 3] rotations.
  void set_mean_pose(const at::Tensor& mean_pose);
  /// Sets the canonical-frame fit: rest_keypoints [K, 3] of the body, weights [K] (canonical_frame_weights).
  /// Until it is set (all weights 0) the frame is the identity and the centre the visible keypoints' mean.
  void set_canonical_frame(const at::Tensor& rest_keypoints, const at::Tensor& weights);

  int64_t num_parameters() const;

  SkelFormerOptions options;
  std::vector<int64_t> parents;

  torch::nn::Embedding keypoint_id{nullptr};  // [K, id] joint-ID embedding of the inputs
  torch::nn::Linear input_embed{nullptr};     // 3 + id -> hidden
  torch::nn::ModuleList encoder;              // EncoderBlock x encoder_blocks
  torch::nn::Embedding joint_query{nullptr};  // [J, id] pose-decoder queries
  torch::nn::Linear query_embed{nullptr};     // id -> hidden
  torch::nn::ModuleList pose_decoder;         // DecoderBlock (with self-attention) x pose_blocks
  ResidualHead pose_head{nullptr};            // hidden -> 9 (shared by the joints); null with per_joint_head
  GroupedResidualHead joint_head{nullptr};    // [J] x (hidden -> 9) with per_joint_head, else null
  at::Tensor shape_query;                     // [1, hidden] the shape decoder's single query
  torch::nn::ModuleList shape_decoder;        // DecoderBlock (cross-attention only) x shape_blocks
  ResidualHead shape_head{nullptr};           // hidden -> S
  at::Tensor mean_pose;                       // buffer [J, 3, 3]
  at::Tensor self_bias;                       // buffer [J, J] (empty [0] when the limit is off)
  at::Tensor frame_template;                  // buffer [K, 3] rest keypoints for the canonical frame
  at::Tensor frame_weights;                   // buffer [K] their weights in the frame fit
};
TORCH_MODULE(SkelFormer);

/// `src` grown to `target`, which may switch on per_joint_head and/or per_joint_ffn and must otherwise equal
/// src's options: every joint's new head / FFN starts as a copy of the shared one and every other parameter and
/// buffer is copied, so both compute the same outputs. Grows a trained model's capacity before training on
/// (train --init).
SkelFormer grow_per_joint(SkelFormer& src, const SkelFormerOptions& target);

/// Inference without gradients, same result as model->forward(): on the CPU a batch of at least 2 x 64 frames is
/// split into one part per intra-op thread, and each thread runs the whole network on its part with
/// single-threaded BLAS (the small matrices of this network scale far better this way than with threads inside
/// each operator). keypoints [B, K, 3], visible [B, K] -> rotations [B, J, 3, 3], betas [B, S].
SkelFormerOutput infer(SkelFormer& model, const at::Tensor& keypoints, const at::Tensor& visible);

/// Multiply-accumulate operations of one forward pass for one frame (linear layers and attention products;
/// the SVD is not counted), as FLOP counters such as fvcore report "FLOPs".
int64_t skelformer_macs_per_frame(const SkelFormerOptions& o);

}  // namespace skelformer
