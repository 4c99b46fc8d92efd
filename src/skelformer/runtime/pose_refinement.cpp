// The pose refinement after the network and the root and shape fits (see fits.h): the algorithm of
// fit/pose_refine.cpp, written per frame with fixed-size 3 x 3 algebra; each parallel loop gives a thread one
// workspace and allocates nothing per frame.
#include "skelformer/runtime/fits.h"

#include <algorithm>
#include <cmath>

#include "skelformer/core/check.h"
#include "skelformer/runtime/fit_helpers.h"

namespace skelformer::runtime {
using namespace fit_detail;

namespace {

// The sparse structure of the Jacobian for the refined joints [0, Jr) (fit/pose_refine.cpp's RefineSetup): each
// keypoint's slots, the refined joints at or above a joint that carries it, and per slot the pairs
// (KeypointBody::pairs) whose joint is at or below the slot's joint. A slot is full when every pair of its keypoint
// is below it (e.g. a hand keypoint and the joints from the wrist up); the full slots of a keypoint are the
// ancestors of its deepest one, the keypoint's anchor.
struct RefineSetup {
  int64_t Jr = 0, N = 0;               // refined joints, unknowns 3 Jr + 3
  std::vector<int32_t> slot_joint;     // [Ns]
  std::vector<int64_t> slot_start;     // [K + 1] keypoint k's slots, joints ascending
  std::vector<double> slot_below;      // [Ns] sum of amount[k, i] over the slot's pairs
  std::vector<char> slot_full;         // [Ns]
  std::vector<int64_t> contrib_start;  // [Ns + 1]
  std::vector<int32_t> contrib_pair;   // the slots' pairs
  std::vector<int32_t> anchor;         // [K] the deepest full slot's joint (-1: no slot)
  std::vector<double> amount;          // [K] sum of amount[k, i] over all pairs of k
};

RefineSetup make_setup(const KeypointBody& body, const KeypointSkinning& skin, int64_t Jr) {
  const auto& parents = body.parents();
  const auto& pairs = body.pairs();
  const auto& start = body.pair_start();
  const int64_t K = body.num_keypoints(), J = body.num_joints();
  auto at_or_below = [&](int64_t i, int64_t j) {  // joint i in joint j's subtree
    for (int64_t a = i; a >= 0; a = parents[a])
      if (a == j) return true;
    return false;
  };
  RefineSetup su;
  su.Jr = Jr;
  su.N = 3 * Jr + 3;
  su.slot_start.push_back(0);
  su.contrib_start.push_back(0);
  su.anchor.assign(K, -1);
  su.amount.assign(K, 0.0);
  std::vector<char> active(Jr);
  for (int64_t k = 0; k < K; ++k) {
    std::fill(active.begin(), active.end(), 0);
    for (int64_t p = start[k]; p < start[k + 1]; ++p) {
      su.amount[k] += skin.amount[k * J + pairs[p].j];
      for (int64_t a = pairs[p].j; a >= 0; a = parents[a])
        if (a < Jr) active[a] = 1;
    }
    for (int64_t j = 0; j < Jr; ++j) {
      if (!active[j]) continue;
      double below = 0;
      for (int64_t p = start[k]; p < start[k + 1]; ++p)
        if (at_or_below(pairs[p].j, j)) {
          su.contrib_pair.push_back(static_cast<int32_t>(p));
          below += skin.amount[k * J + pairs[p].j];
        }
      const int64_t n = static_cast<int64_t>(su.contrib_pair.size()) - su.contrib_start.back();
      const bool full = n == start[k + 1] - start[k];
      if (full) su.anchor[k] = static_cast<int32_t>(j);  // ascending: the last full slot is the deepest
      su.slot_joint.push_back(static_cast<int32_t>(j));
      su.slot_below.push_back(below);
      su.slot_full.push_back(full);
      su.contrib_start.push_back(static_cast<int64_t>(su.contrib_pair.size()));
    }
    su.slot_start.push_back(static_cast<int64_t>(su.slot_joint.size()));
  }
  return su;
}

// Weighted moments of the keypoints X_k (trans 0, amounts A_k) whose anchor is in a joint's subtree: with them the
// full slots' a_kj = X_k - A_k c_j need no per-keypoint sums in the normal equations.
struct Moments {
  Mat3 XX = Mat3::Zero();                                                      // sum w X X^T
  Vec3 AX = Vec3::Zero(), X = Vec3::Zero(), Xr = Vec3::Zero(), Ar = Vec3::Zero();  // sum w A X, w X, w X x r, w A r
  double AA = 0, A = 0;                                                        // sum w A^2, sum w A
  void add(const Moments& o) {
    XX += o.XX, AX += o.AX, X += o.X, Xr += o.Xr, Ar += o.Ar, AA += o.AA, A += o.A;
  }
};

// One thread's workspace for refine_frame.
struct RefineWork {
  FramePose pose, trial;
  std::vector<Mat3> R, Rn, ref;
  std::vector<Vec3> dev, dev_n, r, P, a, s_a, X;
  std::vector<Moments> moments;
  std::vector<double> w;
  Eigen::MatrixXd H, L;
  Eigen::VectorXd g;
  RefineWork(const KeypointBody& body, const RefineSetup& su)
      : pose(body.make_frame()), trial(body.make_frame()), R(body.num_joints()), Rn(body.num_joints()),
        ref(body.num_joints()), dev(su.Jr), dev_n(su.Jr), r(body.num_keypoints()), P(body.pairs().size()),
        a(su.slot_joint.size()), s_a(su.Jr), X(body.num_keypoints()), moments(su.Jr), w(body.num_keypoints()),
        H(su.N, su.N), L(su.N, su.N), g(su.N) {}
};

// The lower Cholesky factor of A in place (reading A's lower triangle), column by column with one matrix-vector
// product each: twice as fast as Eigen's blocked LLT at these sizes (69 and 159). False when A is not positive
// definite.
bool cholesky_in_place(Eigen::MatrixXd& A) {
  const Eigen::Index n = A.rows();
  for (Eigen::Index j = 0; j < n; ++j) {
    if (j > 0) A.col(j).tail(n - j).noalias() -= A.block(j, 0, n - j, j) * A.row(j).head(j).transpose();
    const double d = A(j, j);
    if (!(d > 0)) return false;
    A(j, j) = std::sqrt(d);
    A.col(j).tail(n - j - 1) /= A(j, j);
  }
  return true;
}

double energy(int64_t K, const Vec3* kp, const Vec3& t, const float* y, const std::vector<double>& w,
              const std::vector<Vec3>& dev, double prior) {
  double data = 0, rot = 0;
  for (int64_t k = 0; k < K; ++k) data += w[k] * (kp[k] + t - vec3_from(y + 3 * k)).squaredNorm();
  for (const Vec3& d : dev) rot += d.squaredNorm();
  return data + prior * rot;
}

// The normal equations of one Levenberg-Marquardt step (fit/pose_refine.cpp's refine_steps), from the sparse
// parts: with a_kj = sum over the slot's pairs of (x - c_j) and J_kj = -[a_kj]x, J_kt = I, the lower triangle of
//   H_lj = sum_k w_k ((a_kj . a_kl) I - a_kj a_kl^T) (l >= j),  H_tj = -[sum_k w_k a_kj]x,  H_tt = sum_k w_k I,
// plus the prior; g_j = sum_k w_k a_kj x r_k + prior G_parent(j) dev_j, g_t = sum_k w_k r_k. The terms of two full
// slots come from the moments of the keypoints anchored at or below the deeper joint l (T = sum w a_kj a_kl^T =
// XX - AX c_l^T - c_j AX^T + AA c_j c_l^T); the others are summed per keypoint.
void normal_equations(const KeypointBody& body, const RefineSetup& su, const KeypointSkinning& skin, double prior,
                      RefineWork& ws) {
  const auto& pairs = body.pairs();
  const auto& start = body.pair_start();
  const auto& parents = body.parents();
  const int64_t J = body.num_joints(), K = body.num_keypoints(), Jr = su.Jr;
  const FramePose& pose = ws.pose;
  for (size_t p = 0; p < pairs.size(); ++p) {
    const int64_t i = pairs[p].j, ki = int64_t(pairs[p].k) * J + i;
    ws.P[p] = pose.G[i] * vec3_from(skin.parts.data() + 3 * ki) + double(skin.amount[ki]) * pose.offset[i];
  }
  for (int64_t k = 0; k < K; ++k) {
    Vec3 x = Vec3::Zero();
    for (int64_t p = start[k]; p < start[k + 1]; ++p) x += ws.P[p];
    ws.X[k] = x;
  }
  for (size_t s = 0; s < su.slot_joint.size(); ++s) {
    if (su.slot_full[s]) continue;  // only partial slots are summed per keypoint
    Vec3 x = -su.slot_below[s] * pose.joints[su.slot_joint[s]];
    for (int64_t c = su.contrib_start[s]; c < su.contrib_start[s + 1]; ++c) x += ws.P[su.contrib_pair[c]];
    ws.a[s] = x;
  }
  auto& H = ws.H;
  auto& g = ws.g;
  H.setZero();
  g.setZero();
  std::fill(ws.s_a.begin(), ws.s_a.end(), Vec3::Zero());
  std::fill(ws.moments.begin(), ws.moments.end(), Moments());
  double sw = 0;
  Vec3 gt = Vec3::Zero();
  auto lower_block = [&](int64_t l, int64_t j, const Mat3& T) {  // H_lj += tr(T) I - T
    H.block<3, 3>(3 * l, 3 * j) += T.trace() * Mat3::Identity() - T;
  };
  for (int64_t k = 0; k < K; ++k) {
    const double wk = ws.w[k];
    if (wk == 0) continue;
    const Vec3& r = ws.r[k];
    sw += wk;
    gt += wk * r;
    if (su.anchor[k] < 0) continue;  // carried by no joint
    const double A = su.amount[k], wA = wk * A;
    const Vec3 wX = wk * ws.X[k];
    Moments& m = ws.moments[su.anchor[k]];
    m.XX += wX * ws.X[k].transpose();
    m.AX += A * wX;
    m.X += wX;
    m.Xr += wX.cross(r);
    m.Ar += wA * r;
    m.AA += wA * A;
    m.A += wA;
    for (int64_t s1 = su.slot_start[k]; s1 < su.slot_start[k + 1]; ++s1) {
      const int64_t j = su.slot_joint[s1];
      const bool full1 = su.slot_full[s1];
      const Vec3 a1 = full1 ? Vec3(ws.X[k] - A * pose.joints[j]) : ws.a[s1];
      const Vec3 u = wk * a1;
      if (!full1) {
        ws.s_a[j] += u;
        g.segment<3>(3 * j) += u.cross(r);
      }
      for (int64_t s2 = s1; s2 < su.slot_start[k + 1]; ++s2) {
        if (full1 && su.slot_full[s2]) continue;
        const int64_t l = su.slot_joint[s2];
        const Vec3 v = su.slot_full[s2] ? Vec3(ws.X[k] - A * pose.joints[l]) : ws.a[s2];
        lower_block(l, j, u * v.transpose());
      }
    }
  }
  // The moments of each subtree (children follow their parents), then the full slots' terms.
  for (int64_t l = Jr - 1; l > 0; --l) ws.moments[parents[l]].add(ws.moments[l]);
  for (int64_t l = 0; l < Jr; ++l) {
    const Moments& m = ws.moments[l];
    const Vec3& cl = pose.joints[l];
    for (int64_t j = l; j >= 0; j = parents[j]) {
      const Vec3& cj = pose.joints[j];
      lower_block(l, j, m.XX - m.AX * cl.transpose() - cj * m.AX.transpose() + m.AA * cj * cl.transpose());
    }
    ws.s_a[l] += m.X - m.A * cl;
    g.segment<3>(3 * l) += m.Xr - cl.cross(m.Ar);
  }
  for (int64_t j = 0; j < Jr; ++j) {
    const Vec3& s = ws.s_a[j];
    Mat3 skew_t;  // [s]x^T
    skew_t << 0, s[2], -s[1], -s[2], 0, s[0], s[1], -s[0], 0;
    H.block<3, 3>(3 * Jr, 3 * j) = skew_t;
    const Vec3 dev_world = j == 0 ? ws.dev[0] : Vec3(pose.G[parents[j]] * ws.dev[j]);
    g.segment<3>(3 * j) += prior * dev_world;
  }
  H.block<3, 3>(3 * Jr, 3 * Jr) = sw * Mat3::Identity();
  g.segment<3>(3 * Jr) = gt;
  for (int64_t i = 0; i < 3 * Jr; ++i) H(i, i) += prior;
  for (int64_t i = 3 * Jr; i < su.N; ++i) H(i, i) += 1e-9;
}

// Levenberg-Marquardt for one frame: ref [J, 3, 3] (the start and the prior's reference), y [K, 3], w0 [K]. Leaves
// the rotations in ws.R and the keypoints (trans 0) in ws.pose; returns the translation.
Vec3 refine_frame(const KeypointBody& body, const RefineSetup& su, const KeypointSkinning& skin, const float* ref,
                  const float* y, const float* w0, double prior, const PoseRefineOptions& opt, RefineWork& ws) {
  const int64_t J = body.num_joints(), K = body.num_keypoints(), Jr = su.Jr;
  const auto& parents = body.parents();
  for (int64_t j = 0; j < J; ++j) ws.ref[j] = ws.R[j] = mat3_from(ref + 9 * j);
  std::fill(ws.dev.begin(), ws.dev.end(), Vec3::Zero());
  body.pose_frame(ws.R.data(), skin, ws.pose);
  Vec3 t = robust_translation(K, ws.pose.keypoints.data(), y, w0, 2, opt.inlier_m);
  // Frames with too few keypoints keep their rotations (their step would be zero).
  if (count_weighted(K, w0) < std::max<int64_t>(opt.min_keypoints, 1)) return t;
  double damping = opt.damping;
  for (int it = 0; it < opt.iterations; ++it) {
    for (int64_t k = 0; k < K; ++k) {
      ws.r[k] = ws.pose.keypoints[k] + t - vec3_from(y + 3 * k);
      ws.w[k] = robust_weight(w0[k], ws.r[k].norm(), opt.inlier_m);
    }
    const double e_old = energy(K, ws.pose.keypoints.data(), t, y, ws.w, ws.dev, prior);
    normal_equations(body, su, skin, prior, ws);
    // Damping by the mean of each 3 x 3 diagonal block, then a Cholesky solve (LU if rounding breaks it, as torch).
    for (int64_t b = 0; b <= Jr; ++b) {
      const double m = (ws.H(3 * b, 3 * b) + ws.H(3 * b + 1, 3 * b + 1) + ws.H(3 * b + 2, 3 * b + 2)) / 3.0;
      for (int c = 0; c < 3; ++c) ws.H(3 * b + c, 3 * b + c) += damping * m;
    }
    ws.L = ws.H;
    if (cholesky_in_place(ws.L)) {
      ws.L.triangularView<Eigen::Lower>().solveInPlace(ws.g);
      ws.L.triangularView<Eigen::Lower>().transpose().solveInPlace(ws.g);
    } else {
      Eigen::MatrixXd full = ws.H.selfadjointView<Eigen::Lower>();
      ws.g = full.partialPivLu().solve(ws.g).eval();
    }
    const Eigen::VectorXd& x = ws.g;  // the step is -x
    for (int64_t j = 0; j < J; ++j) ws.Rn[j] = ws.R[j];
    for (int64_t j = 0; j < Jr; ++j) {
      const Vec3 wj = -x.segment<3>(3 * j);
      const Vec3 phi = j == 0 ? wj : Vec3(ws.pose.G[parents[j]].transpose() * wj);
      ws.Rn[j] = axis_angle_to_matrix(phi) * ws.R[j];
      ws.dev_n[j] = matrix_to_axis_angle(ws.Rn[j] * ws.ref[j].transpose());
    }
    const Vec3 tn = t - x.segment<3>(3 * Jr);
    body.pose_frame(ws.Rn.data(), skin, ws.trial);
    const bool accept = energy(K, ws.trial.keypoints.data(), tn, y, ws.w, ws.dev_n, prior) <= e_old;
    damping *= accept ? 0.3 : 10.0;
    if (accept) {
      std::swap(ws.R, ws.Rn);
      std::swap(ws.dev, ws.dev_n);
      std::swap(ws.pose, ws.trial);
      t = tn;
    }
  }
  return robust_translation(K, ws.pose.keypoints.data(), y, w0, 2, opt.inlier_m);
}

// refine_pose with the refined rotations written to `refined` [F, J, 3, 3], which may be `rotations` (each frame
// reads its start before it writes its answer, and the probe fit runs before any frame is written).
PoseRefine refine_pose_to(const KeypointBody& body, int64_t F, const float* rotations, float* refined,
                          const std::vector<float>& betas, const float* keypoints, const float* weight,
                          const PoseRefineOptions& opt) {
  const int64_t J = body.num_joints(), K = body.num_keypoints();
  opt.validate(J);
  check_frames(F, rotations, keypoints, weight, "refine_pose");
  check_betas(body, betas, "refine_pose");
  PoseRefine out;
  out.prior = opt.prior;
  out.trans.resize(F * 3);
  out.keypoints.resize(F * K * 3);
  if (F == 0) return out;
  const auto skin = body.skinning(betas);
  const auto su = make_setup(body, skin, opt.joints);
  if (opt.adaptive_prior) {
    // The keypoint noise from a probe fit on up to probe_frames frames: the median distance of the fitted
    // keypoints from the input over the weighted keypoints, as a per-axis sigma (median of a 3D Gaussian's norm
    // = 1.538 sigma); then the MAP weighting (sigma / rotation_sigma)^2.
    const int64_t n = std::min(F, opt.probe_frames);
    const auto sel = even_frames(F, n);
    std::vector<float> residual(n * K, -1.0f);  // -1 where the weight is 0
#pragma omp parallel
    {
      RefineWork ws(body, su);
#pragma omp for schedule(dynamic, 16)
      for (int64_t i = 0; i < n; ++i) {
        const int64_t f = sel[i];
        const float *y = keypoints + f * K * 3, *w0 = weight + f * K;
        const Vec3 t = refine_frame(body, su, skin, rotations + f * J * 9, y, w0, opt.probe_prior, opt, ws);
        for (int64_t k = 0; k < K; ++k)
          if (w0[k] > 0) residual[i * K + k] = float((ws.pose.keypoints[k] + t - vec3_from(y + 3 * k)).norm());
      }
    }
    residual.erase(std::remove(residual.begin(), residual.end(), -1.0f), residual.end());
    if (!residual.empty()) {
      auto mid = residual.begin() + (residual.size() - 1) / 2;  // the lower median, as torch's median()
      std::nth_element(residual.begin(), mid, residual.end());
      out.noise_m = *mid / 1.538;
      const double sigma = std::max(out.noise_m, opt.noise_floor_m);
      out.prior = sigma * sigma / (opt.rotation_sigma * opt.rotation_sigma);
    }
  }
#pragma omp parallel
  {
    RefineWork ws(body, su);
#pragma omp for schedule(dynamic, 16)
    for (int64_t f = 0; f < F; ++f) {
      const float *y = keypoints + f * K * 3, *w0 = weight + f * K;
      const Vec3 t = refine_frame(body, su, skin, rotations + f * J * 9, y, w0, out.prior, opt, ws);
      for (int64_t j = 0; j < J; ++j) store(ws.R[j], refined + (f * J + j) * 9);
      for (int c = 0; c < 3; ++c) out.trans[f * 3 + c] = static_cast<float>(t[c]);
      for (int64_t k = 0; k < K; ++k)
        for (int c = 0; c < 3; ++c)
          out.keypoints[(f * K + k) * 3 + c] = static_cast<float>(ws.pose.keypoints[k][c] + t[c]);
    }
  }
  return out;
}

}  // namespace

PoseRefine refine_pose(const KeypointBody& body, int64_t F, const float* rotations, const std::vector<float>& betas,
                       const float* keypoints, const float* weight, const PoseRefineOptions& opt) {
  std::vector<float> refined(std::max<int64_t>(F, 0) * body.num_joints() * 9);
  PoseRefine out = refine_pose_to(body, F, rotations, refined.data(), betas, keypoints, weight, opt);
  out.rotations = std::move(refined);
  return out;
}

PoseRefine refine_pose_in_place(const KeypointBody& body, int64_t F, float* rotations,
                                const std::vector<float>& betas, const float* keypoints, const float* weight,
                                const PoseRefineOptions& opt) {
  return refine_pose_to(body, F, rotations, rotations, betas, keypoints, weight, opt);
}

}  // namespace skelformer::runtime
