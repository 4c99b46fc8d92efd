// The attention kernel of attention_kernel.h: softmax(scale Q K^T + bias) V per frame and head, in packets of
// query lanes.
#include "skelformer/runtime/attention_kernel.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace skelformer::runtime::attention {
namespace {

// Attention works on queries in lanes: a key's logits for all queries of a frame are one row of Lp floats (Lq
// padded to whole packets), so the softmax over keys is lane-wise arithmetic across rows (no horizontal sums)
// and both products are broadcast multiply-adds on rows in L1, four independent rows at a time.
using Packet = Eigen::internal::packet_traits<float>::type;
constexpr Index kPacket = Eigen::internal::packet_traits<float>::size;

// For one packet of lanes: out_k = sum_{t < depth} s(k, t) * row(t) for k < N (N = 1 or 4 rows at once).
template <int N, class S, class R>
inline void lane_products(Index depth, const S& s, const R& row, float* const* out) {
  using namespace Eigen::internal;
  Packet a0 = pset1<Packet>(0.f), a1 = a0, a2 = a0, a3 = a0;
  for (Index t = 0; t < depth; ++t) {
    const Packet r = pload<Packet>(row(t));
    a0 = pmadd(pset1<Packet>(s(0, t)), r, a0);
    if constexpr (N == 4) {
      a1 = pmadd(pset1<Packet>(s(1, t)), r, a1);
      a2 = pmadd(pset1<Packet>(s(2, t)), r, a2);
      a3 = pmadd(pset1<Packet>(s(3, t)), r, a3);
    }
  }
  pstore(out[0], a0);
  if constexpr (N == 4) pstore(out[1], a1), pstore(out[2], a2), pstore(out[3], a3);
}

}  // namespace

void attend(const Heads& a, Index n, Index heads, Index D, const uint8_t* key_visible, const float* bias_t,
            float* out, const Scratch& s) {
  using namespace Eigen::internal;
  const Index E = heads * D, Lq = a.Lq, Lk = a.Lk, Lp = padded(Lq);
  const float scale = static_cast<float>(1.0 / std::sqrt(static_cast<double>(D)));
  float* sum = s.sum;
  std::fill(s.qt, s.qt + E * Lp, 0.f);
  auto transpose_queries = [&](const float* q) {
    for (Index i = 0; i < Lq; ++i)
      for (Index c = 0; c < E; ++c) s.qt[c * Lp + i] = scale * q[i * a.q_row + c];
  };
  if (a.q_frame == 0) transpose_queries(a.q);  // the same queries for every frame
  for (Index f = 0; f < n; ++f) {
    const float* K = a.k + f * a.kv_frame;
    const float* V = a.v + f * a.kv_frame;
    Index nv = 0;  // visible keys
    for (Index j = 0; j < Lk; ++j)
      if (key_visible == nullptr || key_visible[f * Lk + j]) s.keys[nv++] = static_cast<int>(j);
    float* o = out + f * Lq * E;
    if (nv == 0) {
      Eigen::Map<Eigen::RowVectorXf> mean(o, E);  // uniform weights: every query gets the values' mean
      mean.setZero();
      for (Index j = 0; j < Lk; ++j) mean += Eigen::Map<const Eigen::RowVectorXf>(V + j * a.kv_row, E);
      mean /= static_cast<float>(Lk);
      for (Index i = 1; i < Lq; ++i) std::copy(o, o + E, o + i * E);
      continue;
    }
    for (Index j = nv; j < nv + 3; ++j) s.keys[j] = s.keys[nv - 1];  // whole blocks of 4 (extra rows unused)
    if (a.q_frame != 0) transpose_queries(a.q + f * a.q_frame);
    for (Index h = 0; h < heads; ++h) {
      const Index c0 = h * D;
      for (Index i0 = 0; i0 < Lp; i0 += kPacket) {
        for (Index r = 0; r < nv; r += 4) {  // logits [key, query] of 4 keys
          float* const rows[4] = {s.pt + r * Lp + i0, s.pt + (r + 1) * Lp + i0, s.pt + (r + 2) * Lp + i0,
                                  s.pt + (r + 3) * Lp + i0};
          lane_products<4>(
              D, [&](int k, Index d) { return K[s.keys[r + k] * a.kv_row + c0 + d]; },
              [&](Index d) { return s.qt + (c0 + d) * Lp + i0; }, rows);
        }
        if (bias_t != nullptr)
          for (Index r = 0; r < nv; ++r)
            pstore(s.pt + r * Lp + i0,
                   padd(pload<Packet>(s.pt + r * Lp + i0), ploadu<Packet>(bias_t + s.keys[r] * Lp + i0)));
        Packet m = pload<Packet>(s.pt + i0), total = pset1<Packet>(0.f);  // exp(max(l - max, -80)), sums
        for (Index r = 1; r < nv; ++r) m = pmax(m, pload<Packet>(s.pt + r * Lp + i0));
        for (Index r = 0; r < nv; ++r) {
          const Packet p = pexp(pmax(psub(pload<Packet>(s.pt + r * Lp + i0), m), pset1<Packet>(-80.f)));
          pstore(s.pt + r * Lp + i0, p);
          total = padd(total, p);
        }
        pstore(sum + i0, total);
        auto weights = [&](Index r) { return s.pt + r * Lp + i0; };  // output [channel, query], 4 channels at once
        Index d = 0;
        for (; d + 4 <= D; d += 4) {
          float* const rows[4] = {s.ot + d * Lp + i0, s.ot + (d + 1) * Lp + i0, s.ot + (d + 2) * Lp + i0,
                                  s.ot + (d + 3) * Lp + i0};
          lane_products<4>(
              nv, [&](int k, Index r) { return V[s.keys[r] * a.kv_row + c0 + d + k]; }, weights, rows);
        }
        for (; d < D; ++d) {
          float* const rows[1] = {s.ot + d * Lp + i0};
          lane_products<1>(
              nv, [&](int, Index r) { return V[s.keys[r] * a.kv_row + c0 + d]; }, weights, rows);
        }
      }
      for (Index i = 0; i < Lq; ++i) {
        const float inv = 1.f / sum[i];
        for (Index d = 0; d < D; ++d) o[i * E + c0 + d] = s.ot[d * Lp + i] * inv;
      }
    }
  }
}

}  // namespace skelformer::runtime::attention
