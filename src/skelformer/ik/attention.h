// Batch-first multi-head attention and the transformer blocks of the skeletal transformer (paper Fig. 2).
//
// Layout: every tensor here is batch first, [B, L, E]. (LibTorch's own torch::nn::MultiheadAttention is
// sequence first, (L, B, E), and has no batch_first switch in 1.13; this module avoids the transposes and
// matches it numerically, see attention_test.cpp.)
//
// Masks:
//   key_mask  [B, Lk] bool, true = this key is hidden (an occluded keypoint): no query attends to it.
//   attn_bias [Lq, Lk] float, added to the attention logits (0 = allowed, large negative = blocked); used for
//             the kinematic-distance mask of the pose decoder.
// Blocked logits use a large finite negative, so a row with every key hidden gives a uniform average, never NaN.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/dropout.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/normalization.h>

#include <vector>

namespace skelformer {

/// Attention logit of a blocked key.
constexpr double kBlockedLogit = -1e9;

class MultiHeadAttentionImpl : public torch::nn::Module {
 public:
  MultiHeadAttentionImpl(int64_t embed_dim, int64_t heads);
  /// query [B, Lq, E], key/value [B, Lk, E] -> [B, Lq, E].
  at::Tensor forward(const at::Tensor& query, const at::Tensor& key, const at::Tensor& value,
                     const at::Tensor& key_mask = {}, const at::Tensor& attn_bias = {});

  int64_t embed_dim, heads;
  at::Tensor in_proj_weight;     // [3E, E] query/key/value projections stacked (LibTorch's layout)
  at::Tensor in_proj_bias;       // [3E]
  torch::nn::Linear out_proj{nullptr};  // output projection (E -> E)
};
TORCH_MODULE(MultiHeadAttention);

/// Two-layer ReLU MLP with dropout: E -> F -> E.
class FeedForwardImpl : public torch::nn::Module {
 public:
  FeedForwardImpl(int64_t embed_dim, int64_t ffn_dim, double dropout);
  at::Tensor forward(const at::Tensor& x);
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
  torch::nn::Dropout drop{nullptr};
};
TORCH_MODULE(FeedForward);

/// Residual MLP head: in -> H, `blocks` x [H -> H -> H with a skip], -> out. ReLU activations.
class ResidualHeadImpl : public torch::nn::Module {
 public:
  ResidualHeadImpl(int64_t in_dim, int64_t hidden, int64_t blocks, int64_t out_dim);
  /// [..., in] -> [..., out].
  at::Tensor forward(const at::Tensor& x);
  torch::nn::Linear input{nullptr}, output{nullptr};
  torch::nn::ModuleList blocks;  // pairs of Linear(H, H)
};
TORCH_MODULE(ResidualHead);

/// The same residual MLP with its own weights for each of G groups (the pose decoder's joints): the layers are
/// batched matrix products over the group axis, so it costs the multiply-adds of the shared head and holds G
/// times its parameters. Weights are stored input-major: w_in [G, in, H], w_blocks[i] [G, H, H],
/// w_out [G, H, out], biases [G, n].
class GroupedResidualHeadImpl : public torch::nn::Module {
 public:
  GroupedResidualHeadImpl(int64_t groups, int64_t in_dim, int64_t hidden, int64_t blocks, int64_t out_dim);
  /// x [B, G, in] -> [B, G, out].
  at::Tensor forward(const at::Tensor& x);
  /// Every group takes the weights of `shared` (the same architecture): the grouped head then computes exactly
  /// what `shared` computes, and training can specialise it per group from there.
  void copy_from_shared(ResidualHeadImpl& shared);
  /// The same for a shared FeedForward (a grouped head with 0 blocks is that MLP: in -> H -> in, ReLU).
  void copy_from_shared(FeedForwardImpl& shared);
  at::Tensor w_in, b_in, w_out, b_out;
  std::vector<at::Tensor> w_blocks, b_blocks;
};
TORCH_MODULE(GroupedResidualHead);

/// Encoder block (post-norm, as in the paper's Fig. 2): x = LN(x + SA(x)); x = LN(x + FFN(x)).
class EncoderBlockImpl : public torch::nn::Module {
 public:
  EncoderBlockImpl(int64_t embed_dim, int64_t heads, int64_t ffn_dim, double dropout);
  /// x [B, L, E], key_mask [B, L] -> [B, L, E].
  at::Tensor forward(const at::Tensor& x, const at::Tensor& key_mask);
  MultiHeadAttention self_attn{nullptr};
  FeedForward ffn{nullptr};
  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr};
  torch::nn::Dropout drop{nullptr};
};
TORCH_MODULE(EncoderBlock);

/// Decoder block: optional masked self-attention over the queries, cross-attention to the memory (the
/// skeletal tokens, occluded ones hidden), FFN; each followed by add & LayerNorm. With `ffn_groups` > 0 the FFN
/// has its own weights for each of that many queries (`grouped_ffn`, no dropout) instead of the shared `ffn`.
class DecoderBlockImpl : public torch::nn::Module {
 public:
  DecoderBlockImpl(int64_t embed_dim, int64_t heads, int64_t ffn_dim, double dropout, bool self_attention,
                   int64_t ffn_groups = 0);
  /// x [B, Lq, E], memory [B, Lk, E], memory_mask [B, Lk] bool, self_bias [Lq, Lq] -> [B, Lq, E].
  at::Tensor forward(const at::Tensor& x, const at::Tensor& memory, const at::Tensor& memory_mask,
                     const at::Tensor& self_bias);
  bool has_self_attention;
  MultiHeadAttention self_attn{nullptr}, cross_attn{nullptr};
  FeedForward ffn{nullptr};                  // null with ffn_groups
  GroupedResidualHead grouped_ffn{nullptr};  // [groups] x (E -> F -> E) with ffn_groups, else null
  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr}, norm3{nullptr};
  torch::nn::Dropout drop{nullptr};
};
TORCH_MODULE(DecoderBlock);



}  // namespace skelformer
