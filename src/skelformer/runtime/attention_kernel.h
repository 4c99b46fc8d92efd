// The runtime network's multi-head attention kernel (network.cpp's attention layers call it); internal to
// sf_runtime. Every pointer it takes into a workspace is 64-byte aligned and every row padded with padded().
#pragma once
#include <cstddef>
#include <cstdint>

namespace skelformer::runtime::attention {

using Index = std::ptrdiff_t;  // Eigen::Index

constexpr Index kLanes = 16;  // rows are padded to a multiple of this (and of the packet size), 64-byte aligned
inline Index padded(Index L) { return (L + kLanes - 1) / kLanes * kLanes; }

// Multi-head attention inputs over n frames. Row i of frame f: queries at q + f * q_frame + i * q_row (q_frame 0:
// the same queries for every frame), keys / values at k|v + f * kv_frame + i * kv_row; head h is channels
// [h D, h D + D).
struct Heads {
  const float* q;
  Index q_row, q_frame;
  const float* k;
  const float* v;
  Index kv_row, kv_frame;
  Index Lq, Lk;
};

struct Scratch {  // 64-byte aligned; Lp = padded(Lq)
  float* qt;      // [E, Lp] the scaled queries of one frame, transposed (padding 0)
  float* pt;      // [Lk + 3, Lp] one head's logits, then weights, by visible key
  float* ot;      // [D, Lp] its unnormalised output, transposed
  float* sum;     // [Lp] per query the sum of the weights
  int* keys;      // [Lk + 3] the visible keys' indices
};

// out [n * Lq, E] = per frame and head softmax(scale Q K^T + bias) V as ik/fused_attention.cpp computes it,
// including its clamp of logits 80 below the row's largest. Hidden keys (key_visible [n, Lk] 0, may be null) are
// left out, i.e. weigh 0 where LibTorch gives them e^-80 of the largest; with every key hidden the weights are
// uniform over all keys (LibTorch's equal blocked logits). bias_t [Lk, Lp]: the bias [Lq, Lk] transposed and
// padded, or null.
void attend(const Heads& a, Index n, Index heads, Index D, const uint8_t* key_visible, const float* bias_t,
            float* out, const Scratch& s);

}  // namespace skelformer::runtime::attention
