// The skeletal transformer's forward pass in Eigen (see network.h); the reference is ik/skeletal_transformer.cpp,
// ik/attention.cpp, ik/fused_attention.cpp, ik/canonical_frame.cpp and geometry/rotation.cpp's SO(3) projection.
//
// Layout: every activation is a row-major float matrix [frames * tokens, width] of one chunk of frames, so each
// linear layer is one matrix product over the chunk (per-joint layers: one per joint, over that joint's rows).
// Weights are stored input-major ([in, out], y = x w + b): LibTorch's Linear weights [out, in] are transposed at
// load time, the grouped (per-joint) layers are input-major already.
#include "skelformer/runtime/network.h"

#include <omp.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <iterator>
#include <limits>
#include <set>

#include "skelformer/core/check.h"
#include "skelformer/runtime/aligned_vector.h"
#include "skelformer/runtime/attention_kernel.h"
#include "skelformer/runtime/rotation3.h"

namespace skelformer::runtime {
namespace {

using attention::attend;
using attention::Heads;
using attention::padded;
using attention::Scratch;

using Index = Eigen::Index;
using Floats = AlignedVector<float>;  // weights: aligned, so that the rounding does not depend on the heap
using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Mat = Eigen::Map<RowMatrix, 0, Eigen::OuterStride<>>;
using CMat = Eigen::Map<const RowMatrix, 0, Eigen::OuterStride<>>;
using CRow = Eigen::Map<const Eigen::RowVectorXf>;
using Mat3d = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
using Mat3f = Eigen::Matrix<float, 3, 3, Eigen::RowMajor>;

constexpr float kLayerNormEps = 1e-5f;  // LibTorch's LayerNorm default
constexpr Index kChunk = 64;            // frames per pass of forward() (activations stay in the caches)
constexpr int64_t kPredictChunk = 128;  // frames per task of predict()

Mat mat(float* p, Index rows, Index cols, Index stride) { return Mat(p, rows, cols, Eigen::OuterStride<>(stride)); }
CMat cmat(const float* p, Index rows, Index cols, Index stride) {
  return CMat(p, rows, cols, Eigen::OuterStride<>(stride));
}

// Eigen parallelises its matrix products with OpenMP on its own outside parallel regions; forward() promises one
// thread, so the calling task's OpenMP thread count is 1 while it runs (the ICV is per task: other threads and
// the caller after the call are unaffected).
class OneOpenMpThread {
 public:
#ifdef _OPENMP
  OneOpenMpThread() : saved_(omp_get_max_threads()) { omp_set_num_threads(1); }
  ~OneOpenMpThread() { omp_set_num_threads(saved_); }

 private:
  int saved_;
#endif
};

// A linear layer's weights as seen by affine(): w [in, out] with row stride w_stride, b [out].
struct Affine {
  const float* w;
  Index w_stride;
  const float* b;
  Index in, out;
};

struct Linear {
  Floats w;  // [in, out] row-major
  Floats b;  // [out]
  Index in = 0, out = 0;
  /// Output columns [c0, c0 + cols) (cols -1: all).
  Affine view(Index c0 = 0, Index cols = -1) const {
    return {w.data() + c0, out, b.data() + c0, in, cols < 0 ? out : cols};
  }
};

// Y [n, out] (row stride sy) = X [n, in] (row stride sx) W + b, or Y += that with `accumulate`.
void affine(const Affine& l, const float* X, Index n, Index sx, float* Y, Index sy, bool accumulate) {
  auto x = cmat(X, n, l.in, sx);
  auto y = mat(Y, n, l.out, sy);
  auto w = cmat(l.w, l.in, l.out, l.w_stride);
  const CRow b(l.b, l.out);
  // The bias row by row: vectorised, where rowwise() on the strided map is not.
  auto row = [&](Index i) { return Eigen::Map<Eigen::RowVectorXf>(Y + i * sy, l.out); };
  if (accumulate) {
    y.noalias() += x * w;
    for (Index i = 0; i < n; ++i) row(i) += b;
  } else {
    for (Index i = 0; i < n; ++i) row(i) = b;  // then += the product (Eigen's "=" would zero y first)
    y.noalias() += x * w;
  }
}

void relu(float* p, Index count) {
  Eigen::Map<Eigen::ArrayXf> a(p, count);
  a = a.max(0.f);
}

struct LayerNorm {
  Floats w, b;  // [E]
  // Rows of X [n, E] normalised in place (biased variance, as LibTorch).
  void apply(float* X, Index n) const {
    const Index E = static_cast<Index>(w.size());
    const CRow gain(w.data(), E), shift(b.data(), E);
    for (Index i = 0; i < n; ++i) {
      Eigen::Map<Eigen::RowVectorXf> r(X + i * E, E);
      const float mean = r.mean();
      const float var = (r.array() - mean).square().mean();
      r = ((r.array() - mean) * (1.f / std::sqrt(var + kLayerNormEps))).matrix().cwiseProduct(gain) + shift;
    }
  }
};

// ReLU MLP: h = relu(x W_in + b), `blocks` x h = relu(h + relu(h A + a) B + b), y = h W_out + b: ik's
// ResidualHead, FeedForward (no blocks) and GroupedResidualHead (one layer list per group).
struct Mlp {
  std::vector<std::vector<Linear>> groups;  // [G][input, (A, B) x blocks, output]; G = 1 when shared
  Index hidden = 0;
  // Group g on X [n, in] (row stride sx) -> Y [n, out] (row stride sy; += with `accumulate`). h, t: scratch of
  // n * hidden floats each (t is used only with blocks). Y may be X (the input is read before Y is written).
  void run(size_t g, const float* X, Index n, Index sx, float* Y, Index sy, bool accumulate, float* h,
           float* t) const {
    const std::vector<Linear>& L = groups[g];
    affine(L[0].view(), X, n, sx, h, hidden, false);
    relu(h, n * hidden);
    for (size_t i = 1; i + 2 < L.size(); i += 2) {
      affine(L[i].view(), h, n, hidden, t, hidden, false);
      relu(t, n * hidden);
      affine(L[i + 1].view(), t, n, hidden, h, hidden, true);
      relu(h, n * hidden);
    }
    affine(L.back().view(), h, n, hidden, Y, sy, accumulate);
  }
};

struct Attention {
  Linear in_proj;   // [E, 3E]: query, key, value projections side by side
  Linear out_proj;  // [E, E]
};

struct Block {  // EncoderBlock or DecoderBlock of ik/attention.h
  bool grouped_ffn = false;
  Attention self, cross;          // self: encoder and pose decoder; cross: decoders
  Mlp ffn;                        // FeedForward, or GroupedResidualHead [J] with grouped_ffn
  LayerNorm norm1, norm2, norm3;  // encoder: norm1 (attention), norm2 (FFN); decoder: 1 self, 2 cross, 3 FFN
};

std::string shape_text(const std::vector<int64_t>& s) {
  std::string t = "[";
  for (size_t i = 0; i < s.size(); ++i) t += (i ? ", " : "") + std::to_string(s[i]);
  return t + "]";
}

// The weight arrays by LibTorch name, checked as they are taken; check_all_taken() refuses any other.
class Arrays {
 public:
  Arrays(const std::map<std::string, NpyArray>& a, const std::string& what) : a_(a), what_(what) {}

  Floats get(const std::string& name, const std::vector<int64_t>& shape) {
    const auto it = a_.find(name);
    SF_THROW_IF(it == a_.end(), "{}: missing array 'model/{}' (expected float32 {} for these options)", what_, name,
                shape_text(shape));
    const NpyArray& a = it->second;
    SF_THROW_IF(a.dtype != DType::kFloat32 || a.shape != shape, "{}: 'model/{}' is {} {}, expected float32 {}",
                what_, name, dtype_name(a.dtype, a.itemsize), a.shape_str(), shape_text(shape));
    Floats v(static_cast<size_t>(a.numel()));
    if (!v.empty()) a.copy_to(v.data());
    for (float x : v) SF_THROW_IF(!std::isfinite(x), "{}: 'model/{}' holds NaN or Inf", what_, name);
    taken_.insert(name);
    return v;
  }
  // A LibTorch linear layer: weight [out, in], bias [out] -> input-major.
  Linear linear(const std::string& weight, const std::string& bias, Index in, Index out) {
    const auto w = get(weight, {out, in});
    Linear l{Floats(w.size()), get(bias, {out}), in, out};
    mat(l.w.data(), in, out, out) = cmat(w.data(), out, in, in).transpose();
    return l;
  }
  Linear linear(const std::string& name, Index in, Index out) {  // Linear `name`
    return linear(name + ".weight", name + ".bias", in, out);
  }
  void check_all_taken() const {
    for (const auto& kv : a_)
      SF_THROW_IF(!taken_.count(kv.first), "{}: 'model/{}' is not an array of the network its options describe",
                  what_, kv.first);
  }

 private:
  const std::map<std::string, NpyArray>& a_;
  const std::string& what_;
  std::set<std::string> taken_;
};

Attention load_attention(Arrays& a, const std::string& name, Index E) {
  return {a.linear(name + ".in_proj_weight", name + ".in_proj_bias", E, 3 * E), a.linear(name + ".out_proj", E, E)};
}

LayerNorm load_norm(Arrays& a, const std::string& name, Index E) {
  return {a.get(name + ".weight", {E}), a.get(name + ".bias", {E})};
}

// ResidualHead `name` (input, blocks.<i>, output) or, with blocks < 0, FeedForward (fc1, fc2).
Mlp load_shared_mlp(Arrays& a, const std::string& name, Index in, Index hidden, int blocks, Index out) {
  Mlp m;
  m.hidden = hidden;
  m.groups.resize(1);
  auto& L = m.groups[0];
  L.push_back(a.linear(name + (blocks < 0 ? ".fc1" : ".input"), in, hidden));
  for (int i = 0; i < 2 * blocks; ++i) L.push_back(a.linear(name + ".blocks." + std::to_string(i), hidden, hidden));
  L.push_back(a.linear(name + (blocks < 0 ? ".fc2" : ".output"), hidden, out));
  return m;
}

// GroupedResidualHead `name`: w_in [G, in, H], b_in [G, H], w_block<i> [G, H, H], b_block<i>, w_out [G, H, out].
Mlp load_grouped_mlp(Arrays& a, const std::string& name, Index G, Index in, Index hidden, int blocks, Index out) {
  struct Layer {
    Floats w, b;
    Index in, out;
  };
  std::vector<Layer> layers;
  layers.push_back({a.get(name + ".w_in", {G, in, hidden}), a.get(name + ".b_in", {G, hidden}), in, hidden});
  for (int i = 0; i < 2 * blocks; ++i) {
    const std::string k = std::to_string(i);
    layers.push_back({a.get(name + ".w_block" + k, {G, hidden, hidden}), a.get(name + ".b_block" + k, {G, hidden}),
                      hidden, hidden});
  }
  layers.push_back({a.get(name + ".w_out", {G, hidden, out}), a.get(name + ".b_out", {G, out}), hidden, out});
  Mlp m;
  m.hidden = hidden;
  m.groups.resize(static_cast<size_t>(G));
  for (Index g = 0; g < G; ++g)
    for (const Layer& l : layers) {
      const float* w = l.w.data() + g * l.in * l.out;
      const float* b = l.b.data() + g * l.out;
      m.groups[g].push_back(
          Linear{Floats(w, w + l.in * l.out), Floats(b, b + l.out), l.in, l.out});
    }
  return m;
}

}  // namespace

struct Network::Weights {
  SkelFormerOptions o;
  std::vector<int64_t> parents;
  Index K, J, E, H, D, S, F, Hh;
  Floats token_const;     // [K, E] keypoint-ID part of the input embedding, plus its bias
  Floats coord_w;         // [3, E] its rows for the keypoint's x, y, z
  std::vector<Block> encoder, pose, shape;
  Floats pose_query0;     // [J, E] pose decoder block 0 after its self-attention and norm1 (the
                                      // joint queries are the same for every frame, and so is that)
  Floats pose_cross_q0;   // [J, E] its cross-attention queries
  Floats shape_query;     // [E]
  Floats shape_cross_q0;  // [E] shape decoder block 0's cross-attention query
  Mlp pose_head, shape_head;          // pose_head grouped [J] with per_joint_head
  std::vector<float> mean_pose;  // [J, 3, 3] Theta_m
  std::vector<Mat3d> mean_local;      // [J] Theta_m in float64
  std::vector<Mat3d> mean_global;     // [J] G_m, Theta_m chained along the tree (global_rotations)
  Floats self_bias_t;     // [J, padded(J)] the pose self-attention bias [J, J] transposed (attend);
                                      // empty with kinematic_distance 0
  Floats frame_template;  // [K, 3] canonical-frame rest keypoints
  Floats frame_weights;   // [K]
};

namespace {
using Weights = Network::Weights;

// Pointers into one forward() workspace for chunks of up to n frames.
struct Buffers {
  float *kp, *x, *big, *att, *q, *qbig, *h1, *h2, *M, *s, *sq;
  Scratch scratch;
  double *frames, *G;  // [n, 3, 3] world_from_canonical; [J, 3, 3] one frame's global rotations
};

// The buffers for chunks of up to n frames in a workspace's vectors (grown as needed), each 64-byte aligned (the
// vectors are, and every size is padded to 16 floats).
Buffers buffers_in(const Weights& w, Index n, AlignedVector<float>& fv, AlignedVector<double>& dv,
                   std::vector<int>& iv) {
  const Index NK = n * w.K, NJ = n * w.J, L = std::max(w.K, w.J), Lp = padded(L);
  const Index sizes[] = {NK * 3, NK * w.E, NK * 3 * w.E, std::max(NK, NJ) * w.E, NJ * w.E, NJ * 3 * w.E,
                         std::max(NK * w.F, NJ * std::max(w.F, w.Hh)), NJ * w.Hh, NJ * 9, n * w.E, n * w.E,
                         w.E * Lp, (L + 3) * Lp, w.D * Lp, Lp};
  Buffers b{};
  float** dest[] = {&b.kp, &b.x, &b.big, &b.att, &b.q, &b.qbig, &b.h1, &b.h2, &b.M, &b.s, &b.sq,
                    &b.scratch.qt, &b.scratch.pt, &b.scratch.ot, &b.scratch.sum};
  size_t total = 0;
  for (Index size : sizes) total += static_cast<size_t>(padded(size));
  if (fv.size() < total) fv.resize(total);
  float* p = fv.data();
  for (size_t i = 0; i < std::size(sizes); ++i) *dest[i] = p, p += padded(sizes[i]);
  if (dv.size() < static_cast<size_t>(9 * (n + w.J))) dv.resize(9 * (n + w.J));
  if (iv.size() < static_cast<size_t>(L + 3)) iv.resize(L + 3);
  b.scratch.keys = iv.data();
  b.frames = dv.data(), b.G = dv.data() + 9 * n;
  return b;
}

// The input in the network's frame: keypoints [n, K, 3] -> out [n, K, 3] (hidden ones 0), frames [n, 3, 3]. With
// the canonical frame as ik/canonical_frame.cpp (float64 here): a weighted Kabsch fit F, c of the visible
// keypoints onto the template, out = F^T (p - c); else out = p - (mean of the visible keypoints).
void network_input(const Weights& w, Index n, const float* kp, const uint8_t* vis, float* out, double* frames) {
  const Index K = w.K;
  for (Index f = 0; f < n; ++f) {
    const float* p = kp + f * K * 3;
    const uint8_t* v = vis + f * K;
    auto point = [&](Index k) { return Eigen::Vector3d(p[3 * k], p[3 * k + 1], p[3 * k + 2]); };
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    Mat3d R = Mat3d::Identity();
    if (w.o.canonical_frame) {
      auto tmpl = [&](Index k) { return Eigen::Vector3d(w.frame_template[3 * k], w.frame_template[3 * k + 1],
                                                         w.frame_template[3 * k + 2]); };
      auto weight = [&](Index k) { return v[k] ? static_cast<double>(w.frame_weights[k] + 1e-3f) : 0.0; };
      double ws = 0;
      Eigen::Vector3d cp = Eigen::Vector3d::Zero(), cq = Eigen::Vector3d::Zero();
      for (Index k = 0; k < K; ++k)
        if (v[k]) ws += weight(k), cp += weight(k) * point(k), cq += weight(k) * tmpl(k);
      ws = std::max(ws, 1e-12);
      cp /= ws, cq /= ws;
      Mat3d Hm = Mat3d::Zero();
      for (Index k = 0; k < K; ++k)
        if (v[k]) Hm += weight(k) * (point(k) - cp) * (tmpl(k) - cq).transpose();
      Hm += 1e-6 * (Hm.cwiseAbs().sum() + 1e-9) * Mat3d::Identity();  // leans a rank < 2 fit to the identity
      R = nearest_rotation(Hm);
      c = cp - R * cq;
    } else {
      double count = 0;
      for (Index k = 0; k < K; ++k)
        if (v[k]) c += point(k), count += 1;
      c /= std::max(count, 1.0);
    }
    for (Index k = 0; k < K; ++k) {
      const Eigen::Vector3d q = v[k] ? Eigen::Vector3d(R.transpose() * (point(k) - c)) : Eigen::Vector3d::Zero();
      for (int i = 0; i < 3; ++i) out[(f * K + k) * 3 + i] = static_cast<float>(q(i));
    }
    Eigen::Map<Mat3d>(frames + 9 * f) = R;
  }
}

// Head outputs M [n, J, 9] -> rotations [n, J, 3, 3]: dTheta = so3(I + M), Theta = Theta_m dTheta (or, with
// global_rotations, G = G_m dTheta and locals from the tree); the root composed with the canonical frame.
void compose_rotations(const Weights& w, Index n, const float* M, const double* frames, double* G, float* out) {
  const Index J = w.J;
  for (Index f = 0; f < n; ++f) {
    for (Index j = 0; j < J; ++j) {
      const Mat3f m = Eigen::Map<const Mat3f>(M + (f * J + j) * 9) + Mat3f::Identity();
      const Mat3d delta = nearest_rotation(m.cast<double>()).cast<float>().cast<double>();  // LibTorch: float
      Eigen::Map<Mat3d>(G + 9 * j) = (w.o.global_rotations ? w.mean_global[j] : w.mean_local[j]) * delta;
    }
    for (Index j = 0; j < J; ++j) {
      Mat3d R = Eigen::Map<const Mat3d>(G + 9 * j);
      if (w.o.global_rotations && j > 0) R = Eigen::Map<const Mat3d>(G + 9 * w.parents[j]).transpose() * R;
      if (j == 0 && w.o.canonical_frame) R = Eigen::Map<const Mat3d>(frames + 9 * f) * R;
      Eigen::Map<Mat3f>(out + (f * J + j) * 9) = R.cast<float>();
    }
  }
}

// Cross-attention of n frames' queries (Q: row stride E, frame stride q_frame, 0 = shared) to the tokens x,
// added to the residual y [n * Lq, E].
void cross_attention(const Weights& w, const Attention& at, const float* Q, Index q_frame, Index Lq, Index n,
                     const uint8_t* vis, float* y, const Buffers& b) {
  const Index E = w.E;
  affine(at.in_proj.view(E, 2 * E), b.x, n * w.K, E, b.big, 2 * E, false);  // keys, values [n K, 2E]
  attend({Q, E, q_frame, b.big, b.big + E, 2 * E, w.K * 2 * E, Lq, w.K}, n, w.H, w.D, vis, nullptr, b.att,
         b.scratch);
  affine(at.out_proj.view(), b.att, n * Lq, E, y, E, true);
}

// Self-attention of n frames' rows y [n * L, E] added to y.
void self_attention(const Weights& w, const Attention& at, Index L, Index n, const uint8_t* vis, const float* bias,
                    float* y, float* qkv, const Buffers& b) {
  const Index E = w.E;
  affine(at.in_proj.view(), y, n * L, E, qkv, 3 * E, false);
  attend({qkv, 3 * E, L * 3 * E, qkv + E, qkv + 2 * E, 3 * E, L * 3 * E, L, L}, n, w.H, w.D, vis, bias, b.att,
         b.scratch);
  affine(at.out_proj.view(), b.att, n * L, E, y, E, true);
}

void run_chunk(const Weights& w, Index n, const float* kp, const uint8_t* vis, float* rotations, float* betas,
               const Buffers& b) {
  const Index K = w.K, J = w.J, E = w.E, NK = n * K, NJ = n * J;
  network_input(w, n, kp, vis, b.kp, b.frames);
  const CMat coord = cmat(w.coord_w.data(), 3, E, E);
  for (Index f = 0; f < n; ++f)  // tokens [n K, E] = [p', id] W + b
    mat(b.x + f * K * E, K, E, E).noalias() =
        cmat(w.token_const.data(), K, E, E) + cmat(b.kp + f * K * 3, K, 3, 3) * coord;
  for (const Block& blk : w.encoder) {
    self_attention(w, blk.self, K, n, vis, nullptr, b.x, b.big, b);
    blk.norm1.apply(b.x, NK);
    blk.ffn.run(0, b.x, NK, E, b.x, E, true, b.h1, b.h2);
    blk.norm2.apply(b.x, NK);
  }
  // Pose decoder: queries [n J, E].
  for (Index f = 0; f < n; ++f) std::copy(w.pose_query0.begin(), w.pose_query0.end(), b.q + f * J * E);
  const float* bias = w.self_bias_t.empty() ? nullptr : w.self_bias_t.data();
  for (size_t i = 0; i < w.pose.size(); ++i) {
    const Block& blk = w.pose[i];
    if (i == 0) {
      cross_attention(w, blk.cross, w.pose_cross_q0.data(), 0, J, n, vis, b.q, b);
    } else {
      self_attention(w, blk.self, J, n, nullptr, bias, b.q, b.qbig, b);
      blk.norm1.apply(b.q, NJ);
      affine(blk.cross.in_proj.view(0, E), b.q, NJ, E, b.qbig, E, false);
      cross_attention(w, blk.cross, b.qbig, J * E, J, n, vis, b.q, b);
    }
    blk.norm2.apply(b.q, NJ);
    if (blk.grouped_ffn)
      for (Index j = 0; j < J; ++j) blk.ffn.run(j, b.q + j * E, n, J * E, b.q + j * E, J * E, true, b.h1, b.h2);
    else
      blk.ffn.run(0, b.q, NJ, E, b.q, E, true, b.h1, b.h2);
    blk.norm3.apply(b.q, NJ);
  }
  if (w.o.per_joint_head)
    for (Index j = 0; j < J; ++j) w.pose_head.run(j, b.q + j * E, n, J * E, b.M + 9 * j, 9 * J, false, b.h1, b.h2);
  else
    w.pose_head.run(0, b.q, NJ, E, b.M, 9, false, b.h1, b.h2);
  compose_rotations(w, n, b.M, b.frames, b.G, rotations);
  // Shape decoder: one query per frame [n, E].
  for (Index f = 0; f < n; ++f) std::copy(w.shape_query.begin(), w.shape_query.end(), b.s + f * E);
  for (size_t i = 0; i < w.shape.size(); ++i) {
    const Block& blk = w.shape[i];
    if (i == 0) {
      cross_attention(w, blk.cross, w.shape_cross_q0.data(), 0, 1, n, vis, b.s, b);
    } else {
      affine(blk.cross.in_proj.view(0, E), b.s, n, E, b.sq, E, false);
      cross_attention(w, blk.cross, b.sq, E, 1, n, vis, b.s, b);
    }
    blk.norm2.apply(b.s, n);
    blk.ffn.run(0, b.s, n, E, b.s, E, true, b.h1, b.h2);
    blk.norm3.apply(b.s, n);
  }
  w.shape_head.run(0, b.s, n, E, betas, w.S, false, b.h1, b.h2);
}

}  // namespace

Network::Workspace::Workspace() = default;
Network::Workspace::~Workspace() = default;

Network::Network(const SkelFormerOptions& o, const std::vector<int64_t>& parents,
                 const std::map<std::string, NpyArray>& arrays, const std::string& what) {
  o.validate(what + ": options");
  auto w = std::make_shared<Weights>();
  w->o = o;
  w->parents = parents;
  w->K = o.num_keypoints, w->J = o.num_joints, w->E = o.hidden, w->H = o.heads, w->D = o.hidden / o.heads;
  w->S = o.num_betas, w->F = o.ffn, w->Hh = o.head_hidden;
  const Index K = w->K, J = w->J, E = w->E, I = o.id_embedding;
  SF_THROW_IF(static_cast<Index>(parents.size()) != J, "{}: the skeleton has {} joints but the options say {}", what,
              parents.size(), J);
  for (Index j = 0; j < J; ++j)
    SF_THROW_IF(parents[j] < -1 || parents[j] >= j || (o.global_rotations && (j == 0) != (parents[j] == -1)),
                "{}: parents[{}] = {}, expected -1 (a root; with global_rotations joint 0 and only it) or a "
                "joint that precedes it", what, j, parents[j]);
  Arrays a(arrays, what);
  const auto ids = a.get("keypoint_id.weight", {K, I});
  const Linear embed = a.linear("input_embed", 3 + I, E);  // [3 + id, E]
  w->coord_w.assign(embed.w.begin(), embed.w.begin() + 3 * E);
  w->token_const.resize(K * E);
  mat(w->token_const.data(), K, E, E) = cmat(ids.data(), K, I, I) * cmat(embed.w.data() + 3 * E, I, E, E);
  mat(w->token_const.data(), K, E, E).rowwise() += CRow(embed.b.data(), E);
  auto block = [&](const std::string& name, bool self, bool cross, bool grouped) {
    Block b;
    b.grouped_ffn = grouped;
    if (self) b.self = load_attention(a, name + ".self_attn", E);
    if (cross) b.cross = load_attention(a, name + ".cross_attn", E);
    b.ffn = grouped ? load_grouped_mlp(a, name + ".grouped_ffn", J, E, o.ffn, 0, E)
                    : load_shared_mlp(a, name + ".ffn", E, o.ffn, -1, E);
    if (self) b.norm1 = load_norm(a, name + ".norm1", E);
    b.norm2 = load_norm(a, name + ".norm2", E);
    if (cross) b.norm3 = load_norm(a, name + ".norm3", E);
    return b;
  };
  for (int i = 0; i < o.encoder_blocks; ++i)
    w->encoder.push_back(block("encoder." + std::to_string(i), true, false, false));
  for (int i = 0; i < o.pose_blocks; ++i)
    w->pose.push_back(block("pose_decoder." + std::to_string(i), true, true, o.per_joint_ffn));
  for (int i = 0; i < o.shape_blocks; ++i)
    w->shape.push_back(block("shape_decoder." + std::to_string(i), false, true, false));
  w->pose_head = o.per_joint_head ? load_grouped_mlp(a, "joint_head", J, E, o.head_hidden, o.head_blocks, 9)
                                  : load_shared_mlp(a, "pose_head", E, o.head_hidden, o.head_blocks, 9);
  w->shape_head = load_shared_mlp(a, "shape_head", E, o.head_hidden, o.head_blocks, w->S);
  w->shape_query = a.get("shape_query", {1, E});
  {
    const Floats m = a.get("mean_pose", {J, 3, 3});
    w->mean_pose.assign(m.begin(), m.end());
  }
  const auto bias = a.get("self_bias", o.kinematic_distance > 0 ? std::vector<int64_t>{J, J} : std::vector<int64_t>{0});
  if (!bias.empty()) {
    w->self_bias_t.assign(J * padded(J), 0.f);
    for (Index i = 0; i < J; ++i)
      for (Index j = 0; j < J; ++j) w->self_bias_t[j * padded(J) + i] = bias[i * J + j];
  }
  w->frame_template = a.get("frame_template", {K, 3});
  w->frame_weights = a.get("frame_weights", {K});
  const auto joint_query = a.get("joint_query.weight", {J, I});
  const Linear query_embed = a.linear("query_embed", I, E);
  a.check_all_taken();

  for (Index j = 0; j < J; ++j) {
    w->mean_local.push_back(Eigen::Map<const Mat3f>(w->mean_pose.data() + 9 * j).cast<double>());
    w->mean_global.push_back(parents[j] < 0 ? w->mean_local[j] : Mat3d(w->mean_global[parents[j]] * w->mean_local[j]));
  }
  // The decoders' first queries do not depend on the input: block 0's self-attention (pose) and its
  // cross-attention query projections are computed once here.
  Workspace ws;
  const Buffers b = buffers_in(*w, 1, ws.f_, ws.d_, ws.i_);
  w->pose_query0.resize(J * E);
  affine(query_embed.view(), joint_query.data(), J, I, w->pose_query0.data(), E, false);
  self_attention(*w, w->pose[0].self, J, 1, nullptr, w->self_bias_t.empty() ? nullptr : w->self_bias_t.data(),
                 w->pose_query0.data(), b.qbig, b);
  w->pose[0].norm1.apply(w->pose_query0.data(), J);
  w->pose_cross_q0.resize(J * E);
  affine(w->pose[0].cross.in_proj.view(0, E), w->pose_query0.data(), J, E, w->pose_cross_q0.data(), E, false);
  w->shape_cross_q0.resize(E);
  affine(w->shape[0].cross.in_proj.view(0, E), w->shape_query.data(), 1, E, w->shape_cross_q0.data(), E, false);
  w_ = std::move(w);
}

Network::~Network() = default;
Network::Network(const Network&) = default;
Network& Network::operator=(const Network&) = default;

const SkelFormerOptions& Network::options() const { return w_->o; }
const std::vector<int64_t>& Network::parents() const { return w_->parents; }
const std::vector<float>& Network::mean_pose() const { return w_->mean_pose; }

void Network::forward(int64_t B, const float* keypoints, const uint8_t* visible, float* rotations,
                      float* betas) const {
  Workspace ws;
  forward(B, keypoints, visible, rotations, betas, ws);
}

void Network::forward(int64_t B, const float* keypoints, const uint8_t* visible, float* rotations, float* betas,
                      Workspace& ws) const {
  SF_THROW_IF(B < 0, "Network::forward: B = {} frames", B);
  if (B == 0) return;
  SF_THROW_IF(!keypoints || !visible || !rotations || !betas, "Network::forward: null input or output");
  [[maybe_unused]] OneOpenMpThread one_thread;
  const Weights& w = *w_;
  const Index cap = std::min<Index>(B, kChunk);
  const Buffers b = buffers_in(w, cap, ws.f_, ws.d_, ws.i_);
  for (Index s = 0; s < B; s += kChunk) {
    const Index n = std::min<Index>(kChunk, B - s);
    run_chunk(w, n, keypoints + s * w.K * 3, visible + s * w.K, rotations + s * w.J * 9, betas + s * w.S, b);
  }
}

const std::vector<int>& smplh_joint_flip() {
  static const std::vector<int> perm = [] {
    std::vector<int> p = {0, 2, 1, 3, 5, 4, 6, 8, 7, 9, 11, 10, 12, 14, 13, 15, 17, 16, 19, 18, 21, 20};  // body
    p.resize(52);
    for (int j = 0; j < 15; ++j) p[22 + j] = 37 + j, p[37 + j] = 22 + j;  // left hand <-> right hand
    return p;
  }();
  return perm;
}

void predict(const Network& net, int64_t B, const float* keypoints, const uint8_t* visible,
             const std::vector<int>& keypoint_flip, bool mirror_test, float* rotations, float* betas) {
  const auto& o = net.options();
  const int64_t K = o.num_keypoints, J = o.num_joints, S = o.num_betas;
  if (mirror_test) {
    SF_THROW_IF(static_cast<int64_t>(keypoint_flip.size()) != K, "predict: keypoint_flip has {} entries, expected {}",
                keypoint_flip.size(), K);
    for (int k : keypoint_flip) SF_THROW_IF(k < 0 || k >= K, "predict: keypoint_flip entry {} is not a keypoint", k);
    SF_THROW_IF(J != 52, "predict: the mirror test needs an SMPL+H skeleton (52 joints), the network has {}", J);
  }
  SF_THROW_IF(B < 0, "predict: B = {} frames", B);
  const int64_t chunks = (B + kPredictChunk - 1) / kPredictChunk;
  const std::vector<int>& joint_flip = smplh_joint_flip();
  std::exception_ptr error;
#pragma omp parallel
  {
    Network::Workspace ws;
    Floats mkp, mrot, mbetas;  // the mirrored chunk [n, K, 3] and its answer
    std::vector<uint8_t> mvis;
#pragma omp for schedule(dynamic)
    for (int64_t c = 0; c < chunks; ++c) {
      try {
        const int64_t s = c * kPredictChunk, n = std::min(kPredictChunk, B - s);
        float* R = rotations + s * J * 9;
        float* beta = betas + s * S;
        net.forward(n, keypoints + s * K * 3, visible + s * K, R, beta, ws);
        if (!mirror_test) continue;
        mkp.resize(n * K * 3), mvis.resize(n * K), mrot.resize(n * J * 9), mbetas.resize(n * S);
        for (int64_t f = 0; f < n; ++f)
          for (int64_t k = 0; k < K; ++k) {
            const int64_t from = (s + f) * K + keypoint_flip[k], to = f * K + k;
            mkp[3 * to] = -keypoints[3 * from];
            mkp[3 * to + 1] = keypoints[3 * from + 1];
            mkp[3 * to + 2] = keypoints[3 * from + 2];
            mvis[to] = visible[from];
          }
        net.forward(n, mkp.data(), mvis.data(), mrot.data(), mbetas.data(), ws);
        const Mat3d Sx = Eigen::Vector3d(-1, 1, 1).asDiagonal();
        for (int64_t f = 0; f < n; ++f) {
          for (int64_t j = 0; j < J; ++j) {
            const Mat3d back =
                Sx * Eigen::Map<const Mat3f>(mrot.data() + (f * J + joint_flip[j]) * 9).cast<double>() * Sx;
            Eigen::Map<Mat3f> out(R + (f * J + j) * 9);
            out = rotation_midpoint(out.cast<double>(), back).cast<float>();
          }
          for (int64_t i = 0; i < S; ++i) beta[f * S + i] = 0.5f * (beta[f * S + i] + mbetas[f * S + i]);
        }
      } catch (...) {
#pragma omp critical(skelformer_runtime_predict)
        if (!error) error = std::current_exception();
      }
    }
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace skelformer::runtime
