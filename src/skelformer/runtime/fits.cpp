// The root and shape fits after the network on a KeypointBody, and the robust weights they share with the pose
// refinement (pose_refinement.cpp); see fits.h. The algorithms are those of fit/sequence_fit.cpp, written per
// frame: each parallel loop gives a thread one workspace and allocates nothing per frame.
#include "skelformer/runtime/fits.h"

#include <algorithm>
#include <cmath>

#include "skelformer/core/check.h"
#include "skelformer/runtime/fit_helpers.h"

namespace skelformer::runtime {
using namespace fit_detail;

namespace {

// Weighted rigid Procrustes (geometry/procrustes.h's rigid_procrustes) of x onto y: y ~ Q x + t.
void rigid_procrustes(int64_t K, const Vec3* x, const float* y, const double* w, Mat3& Q, Vec3& t) {
  double W = 0;
  for (int64_t k = 0; k < K; ++k) W += w[k];
  W = std::max(W, 1e-30);
  Vec3 mx = Vec3::Zero(), my = Vec3::Zero();
  for (int64_t k = 0; k < K; ++k) {
    mx += (w[k] / W) * x[k];
    my += (w[k] / W) * vec3_from(y + 3 * k);
  }
  Mat3 cov = Mat3::Zero();
  for (int64_t k = 0; k < K; ++k) cov += (vec3_from(y + 3 * k) - my) * ((w[k] / W) * (x[k] - mx)).transpose();
  Q = nearest_rotation(cov);
  t = my - Q * mx;
}

}  // namespace

// ---- Robust weights and translation ----

double robust_weight(double w, double residual, double inlier_m) {
  return w * std::min(inlier_m / std::max(residual, 1e-9), 1.0);
}

Vec3 robust_translation(int64_t K, const Vec3* kp, const float* y, const float* w0, int reweightings,
                        double inlier_m) {
  Vec3 t = Vec3::Zero();
  for (int pass = 0; pass <= reweightings; ++pass) {
    Vec3 num = Vec3::Zero();
    double den = 0;
    for (int64_t k = 0; k < K; ++k) {
      const Vec3 d = vec3_from(y + 3 * k) - kp[k];
      const double w = pass == 0 ? double(w0[k]) : robust_weight(w0[k], (d - t).norm(), inlier_m);
      num += w * d;
      den += w;
    }
    t = num / std::max(den, 1e-9);
  }
  return t;
}

// ---- Root fit ----


RootFit fit_root(const KeypointBody& body, int64_t F, const float* rotations, const std::vector<float>& betas,
                 const float* keypoints, const float* weight, const RootFitOptions& opt) {
  opt.validate();
  check_frames(F, rotations, keypoints, weight, "fit_root");
  check_betas(body, betas, "fit_root");
  const int64_t J = body.num_joints(), K = body.num_keypoints();
  const auto skin = body.skinning(betas);
  RootFit fit{std::vector<float>(F * 9), std::vector<float>(F * 3)};
#pragma omp parallel
  {
    FramePose pose = body.make_frame();
    std::vector<Mat3> R(J);
    std::vector<double> rw(K);
#pragma omp for schedule(static)
    for (int64_t f = 0; f < F; ++f) {
      const float *y = keypoints + f * K * 3, *w0 = weight + f * K;
      for (int64_t j = 0; j < J; ++j) R[j] = mat3_from(rotations + (f * J + j) * 9);
      body.pose_frame(R.data(), skin, pose);
      Vec3* kp = pose.keypoints.data();
      Mat3 root = R[0];
      if (opt.rotate && count_weighted(K, w0) >= opt.min_keypoints) {
        for (int64_t k = 0; k < K; ++k) rw[k] = w0[k];
        Mat3 Q;
        Vec3 t;
        for (int pass = 0; pass <= opt.reweightings; ++pass) {
          rigid_procrustes(K, kp, y, rw.data(), Q, t);
          if (pass < opt.reweightings)
            for (int64_t k = 0; k < K; ++k)
              rw[k] = robust_weight(w0[k], (Q * kp[k] + t - vec3_from(y + 3 * k)).norm(), opt.inlier_m);
        }
        const Vec3 j0 = pose.joints[0];  // fixed by Q
        for (int64_t k = 0; k < K; ++k) kp[k] = Q * (kp[k] - j0) + j0;
        root = Q * root;
      }
      store(root, fit.root.data() + f * 9);
      const Vec3 t = robust_translation(K, kp, y, w0, opt.reweightings, opt.inlier_m);
      for (int c = 0; c < 3; ++c) fit.trans[f * 3 + c] = static_cast<float>(t[c]);
    }
  }
  return fit;
}

// ---- Shape fit ----


std::vector<float> fit_sequence_betas(const KeypointBody& body, int64_t F, const float* rotations,
                                      const float* keypoints, const float* weight,
                                      const std::vector<float>& betas_init, const ShapeFitOptions& opt) {
  opt.validate();
  check_frames(F, rotations, keypoints, weight, "fit_sequence_betas");
  check_betas(body, betas_init, "fit_sequence_betas");
  using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const int64_t J = body.num_joints(), K = body.num_keypoints(), S = static_cast<int64_t>(betas_init.size());
  if (F == 0 || S == 0) return betas_init;
  const int64_t n = std::min(F, opt.max_frames), rows = 3 * K;
  const auto sel = even_frames(F, n);
  const auto skin0 = body.skinning(std::vector<float>(S, 0.0f));
  // Per selected frame: the keypoints' affine map of the betas, kp = k0 + A b (A [3K, S], rows 3 k + c), and the
  // input relative to k0. Then per pass the same map centred on its weighted mean (the frame's translation
  // eliminated), kept for the reweighting.
  std::vector<double> A(n * rows * S), Ac(n * rows * S), y(n * rows), yc(n * rows), w0(n * K), w(n * K);
  std::vector<double> Mf(n * S * S), vf(n * S);
#pragma omp parallel
  {
    FramePose pose = body.make_frame();
    std::vector<Mat3> R(J);
#pragma omp for schedule(static)
    for (int64_t i = 0; i < n; ++i) {
      const int64_t f = sel[i];
      for (int64_t j = 0; j < J; ++j) R[j] = mat3_from(rotations + (f * J + j) * 9);
      body.pose_frame(R.data(), skin0, pose);
      body.keypoint_shape_jacobian(pose, S, A.data() + i * rows * S);
      for (int64_t k = 0; k < K; ++k) {
        w0[i * K + k] = weight[f * K + k];
        for (int c = 0; c < 3; ++c) y[i * rows + 3 * k + c] = keypoints[(f * K + k) * 3 + c] - pose.keypoints[k][c];
      }
    }
  }
  double total = 0;
  for (double x : w0) total += x;
  if (!(total > 0)) return betas_init;
  w = w0;
  Eigen::VectorXd b0(S), b(S);
  for (int64_t s = 0; s < S; ++s) b0[s] = betas_init[s];
  std::vector<float> bf(betas_init);
  for (int pass = 0; pass <= opt.reweightings; ++pass) {
#pragma omp parallel
    {
      RowMat WA(rows, S);
      Eigen::Matrix<double, 3, Eigen::Dynamic> meanA(3, S);
#pragma omp for schedule(static)
      for (int64_t i = 0; i < n; ++i) {
        Eigen::Map<const RowMat> Ai(A.data() + i * rows * S, rows, S);
        Eigen::Map<RowMat> Ci(Ac.data() + i * rows * S, rows, S);
        Eigen::Map<Eigen::VectorXd> yi(yc.data() + i * rows, rows);
        const double* wi = w.data() + i * K;
        double ws = 0;
        for (int64_t k = 0; k < K; ++k) ws += wi[k];
        ws = std::max(ws, 1e-12);
        meanA.setZero();
        Vec3 meany = Vec3::Zero();
        for (int64_t k = 0; k < K; ++k) {
          meanA += wi[k] * Ai.middleRows<3>(3 * k);
          meany += wi[k] * Eigen::Map<const Vec3>(y.data() + i * rows + 3 * k);
        }
        meanA /= ws;
        meany /= ws;
        for (int64_t k = 0; k < K; ++k) {
          Ci.middleRows<3>(3 * k) = Ai.middleRows<3>(3 * k) - meanA;
          yi.segment<3>(3 * k) = Eigen::Map<const Vec3>(y.data() + i * rows + 3 * k) - meany;
          WA.middleRows<3>(3 * k) = wi[k] * Ci.middleRows<3>(3 * k);
        }
        Eigen::Map<Eigen::MatrixXd>(Mf.data() + i * S * S, S, S).noalias() = WA.transpose() * Ci;
        Eigen::Map<Eigen::VectorXd>(vf.data() + i * S, S).noalias() = WA.transpose() * yi;
      }
    }
    // The frames' normal equations summed in frame order (independent of the thread count).
    Eigen::MatrixXd M = opt.prior * Eigen::MatrixXd::Identity(S, S);
    Eigen::VectorXd v = opt.prior * b0;
    for (int64_t i = 0; i < n; ++i) {
      M += Eigen::Map<const Eigen::MatrixXd>(Mf.data() + i * S * S, S, S);
      v += Eigen::Map<const Eigen::VectorXd>(vf.data() + i * S, S);
    }
    b = M.partialPivLu().solve(v);
    for (int64_t s = 0; s < S; ++s) bf[s] = static_cast<float>(b[s]);
    if (pass == opt.reweightings) break;
    Eigen::VectorXd bq(S);  // the reweighting uses the float betas, as the torch fit does
    for (int64_t s = 0; s < S; ++s) bq[s] = bf[s];
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < n; ++i) {
      Eigen::Map<const RowMat> Ci(Ac.data() + i * rows * S, rows, S);
      for (int64_t k = 0; k < K; ++k) {
        const Vec3 r = Ci.middleRows<3>(3 * k) * bq - Eigen::Map<const Vec3>(yc.data() + i * rows + 3 * k);
        w[i * K + k] = robust_weight(w0[i * K + k], r.norm(), opt.inlier_m);
      }
    }
  }
  return bf;
}

}  // namespace skelformer::runtime
