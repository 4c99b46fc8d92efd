#include "skelformer/ik/attention.h"

#include <cmath>

#include "skelformer/ik/fused_attention.h"

namespace skelformer {
namespace F = torch::nn::functional;

MultiHeadAttentionImpl::MultiHeadAttentionImpl(int64_t e, int64_t h) : embed_dim(e), heads(h) {
  TORCH_CHECK(e % h == 0, "MultiHeadAttention: embed_dim ", e, " is not a multiple of heads ", h);
  in_proj_weight = register_parameter("in_proj_weight", torch::empty({3 * e, e}));
  in_proj_bias = register_parameter("in_proj_bias", torch::zeros({3 * e}));
  out_proj = register_module("out_proj", torch::nn::Linear(e, e));
  torch::nn::init::xavier_uniform_(in_proj_weight);
  torch::nn::init::zeros_(out_proj->bias);
}

at::Tensor MultiHeadAttentionImpl::forward(const at::Tensor& query, const at::Tensor& key,
                                           const at::Tensor& value, const at::Tensor& key_mask,
                                           const at::Tensor& attn_bias) {
  const int64_t E = embed_dim, H = heads, D = E / H;
  at::Tensor q, k, v;
  if (query.is_same(key) && key.is_same(value)) {
    auto qkv = F::linear(query, in_proj_weight, in_proj_bias).chunk(3, -1);
    q = qkv[0], k = qkv[1], v = qkv[2];
  } else {
    auto w = in_proj_weight.split(E, 0);
    auto b = in_proj_bias.split(E, 0);
    q = F::linear(query, w[0], b[0]);
    if (key.is_same(value)) {
      auto kv = F::linear(key, in_proj_weight.slice(0, E), in_proj_bias.slice(0, E)).chunk(2, -1);
      k = kv[0], v = kv[1];
    } else {
      k = F::linear(key, w[1], b[1]);
      v = F::linear(value, w[2], b[2]);
    }
  }
  auto out = multi_head_attention(q, k, v, H, 1.0 / std::sqrt(static_cast<double>(D)), key_mask, attn_bias);
  return out_proj(out);
}

FeedForwardImpl::FeedForwardImpl(int64_t e, int64_t f, double dropout) {
  fc1 = register_module("fc1", torch::nn::Linear(e, f));
  fc2 = register_module("fc2", torch::nn::Linear(f, e));
  drop = register_module("drop", torch::nn::Dropout(dropout));
}

at::Tensor FeedForwardImpl::forward(const at::Tensor& x) { return fc2(drop(torch::relu(fc1(x)))); }

EncoderBlockImpl::EncoderBlockImpl(int64_t e, int64_t h, int64_t f, double dropout) {
  self_attn = register_module("self_attn", MultiHeadAttention(e, h));
  ffn = register_module("ffn", FeedForward(e, f, dropout));
  norm1 = register_module("norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({e})));
  norm2 = register_module("norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({e})));
  drop = register_module("drop", torch::nn::Dropout(dropout));
}

at::Tensor EncoderBlockImpl::forward(const at::Tensor& x, const at::Tensor& key_mask) {
  auto y = norm1(x + drop(self_attn->forward(x, x, x, key_mask)));
  return norm2(y + drop(ffn(y)));
}

DecoderBlockImpl::DecoderBlockImpl(int64_t e, int64_t h, int64_t f, double dropout, bool self_attention,
                                   int64_t ffn_groups)
    : has_self_attention(self_attention) {
  if (self_attention) {
    self_attn = register_module("self_attn", MultiHeadAttention(e, h));
    norm1 = register_module("norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({e})));
  }
  cross_attn = register_module("cross_attn", MultiHeadAttention(e, h));
  if (ffn_groups > 0)
    grouped_ffn = register_module("grouped_ffn", GroupedResidualHead(ffn_groups, e, f, 0, e));
  else
    ffn = register_module("ffn", FeedForward(e, f, dropout));
  norm2 = register_module("norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({e})));
  norm3 = register_module("norm3", torch::nn::LayerNorm(torch::nn::LayerNormOptions({e})));
  drop = register_module("drop", torch::nn::Dropout(dropout));
}

at::Tensor DecoderBlockImpl::forward(const at::Tensor& x, const at::Tensor& memory,
                                     const at::Tensor& memory_mask, const at::Tensor& self_bias) {
  auto y = x;
  if (has_self_attention) y = norm1(y + drop(self_attn->forward(y, y, y, at::Tensor(), self_bias)));
  y = norm2(y + drop(cross_attn->forward(y, memory, memory, memory_mask)));
  return norm3(y + drop(grouped_ffn ? grouped_ffn(y) : ffn(y)));
}

ResidualHeadImpl::ResidualHeadImpl(int64_t in_dim, int64_t hidden, int64_t n, int64_t out_dim) {
  input = register_module("input", torch::nn::Linear(in_dim, hidden));
  blocks = register_module("blocks", torch::nn::ModuleList());
  for (int64_t i = 0; i < 2 * n; ++i) blocks->push_back(torch::nn::Linear(hidden, hidden));
  output = register_module("output", torch::nn::Linear(hidden, out_dim));
}

at::Tensor ResidualHeadImpl::forward(const at::Tensor& x) {
  auto h = torch::relu(input(x));
  for (size_t i = 0; i + 1 < blocks->size(); i += 2) {
    auto a = blocks[i]->as<torch::nn::Linear>();
    auto b = blocks[i + 1]->as<torch::nn::Linear>();
    h = torch::relu(h + b->forward(torch::relu(a->forward(h))));
  }
  return output(h);
}

GroupedResidualHeadImpl::GroupedResidualHeadImpl(int64_t g, int64_t in_dim, int64_t hidden, int64_t n,
                                                 int64_t out_dim) {
  // LibTorch's Linear initialisation, per group: U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for weights and biases.
  auto uniform = [](std::vector<int64_t> shape, int64_t fan_in) {
    const double a = 1.0 / std::sqrt(static_cast<double>(fan_in));
    return torch::empty(shape).uniform_(-a, a);
  };
  w_in = register_parameter("w_in", uniform({g, in_dim, hidden}, in_dim));
  b_in = register_parameter("b_in", uniform({g, hidden}, in_dim));
  for (int64_t i = 0; i < 2 * n; ++i) {
    w_blocks.push_back(register_parameter("w_block" + std::to_string(i), uniform({g, hidden, hidden}, hidden)));
    b_blocks.push_back(register_parameter("b_block" + std::to_string(i), uniform({g, hidden}, hidden)));
  }
  w_out = register_parameter("w_out", uniform({g, hidden, out_dim}, hidden));
  b_out = register_parameter("b_out", uniform({g, out_dim}, hidden));
}

at::Tensor GroupedResidualHeadImpl::forward(const at::Tensor& x) {
  TORCH_CHECK(x.dim() == 3 && x.size(1) == w_in.size(0) && x.size(2) == w_in.size(1),
              "GroupedResidualHead: input must be [B, ", w_in.size(0), ", ", w_in.size(1), "], got ", x.sizes());
  // [G, B, *] inside: one matrix product per group.
  auto layer = [](const at::Tensor& h, const at::Tensor& w, const at::Tensor& b) {
    return torch::baddbmm(b.unsqueeze(1), h, w);
  };
  auto h = torch::relu(layer(x.transpose(0, 1), w_in, b_in));
  for (size_t i = 0; i + 1 < w_blocks.size(); i += 2)
    h = torch::relu(h + layer(torch::relu(layer(h, w_blocks[i], b_blocks[i])), w_blocks[i + 1], b_blocks[i + 1]));
  return layer(h, w_out, b_out).transpose(0, 1);
}

namespace {
// Every group of (w [G, in, out], b [G, out]) takes the shared layer's weight [out, in] and bias [out].
void copy_linear_to_groups(at::Tensor& w, at::Tensor& b, const torch::nn::LinearImpl& l) {
  w.copy_(l.weight.t().unsqueeze(0).expand_as(w));
  b.copy_(l.bias.unsqueeze(0).expand_as(b));
}
}  // namespace

void GroupedResidualHeadImpl::copy_from_shared(ResidualHeadImpl& shared) {
  TORCH_CHECK(shared.blocks->size() == w_blocks.size() && shared.input->weight.size(1) == w_in.size(1) &&
                  shared.input->weight.size(0) == w_in.size(2) && shared.output->weight.size(0) == w_out.size(2),
              "GroupedResidualHead::copy_from_shared: the shared head has another architecture");
  torch::NoGradGuard ng;
  copy_linear_to_groups(w_in, b_in, *shared.input);
  for (size_t i = 0; i < w_blocks.size(); ++i)
    copy_linear_to_groups(w_blocks[i], b_blocks[i], *shared.blocks[i]->as<torch::nn::Linear>());
  copy_linear_to_groups(w_out, b_out, *shared.output);
}

void GroupedResidualHeadImpl::copy_from_shared(FeedForwardImpl& shared) {
  TORCH_CHECK(w_blocks.empty() && shared.fc1->weight.size(1) == w_in.size(1) &&
                  shared.fc1->weight.size(0) == w_in.size(2) && shared.fc2->weight.size(0) == w_out.size(2),
              "GroupedResidualHead::copy_from_shared: the feed-forward layer has another architecture");
  torch::NoGradGuard ng;
  copy_linear_to_groups(w_in, b_in, *shared.fc1);
  copy_linear_to_groups(w_out, b_out, *shared.fc2);
}

}  // namespace skelformer
