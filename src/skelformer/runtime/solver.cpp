#include "skelformer/runtime/solver.h"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/keypoints/layout.h"
#include "skelformer/runtime/fits.h"
#include "skelformer/runtime/keypoint_body.h"
#include "skelformer/runtime/network.h"

namespace skelformer {

void SolveSettings::validate() const {
  SF_THROW_IF(batch < 1, "solve: batch must be >= 1, got {}", batch);
  SF_THROW_IF(!(min_confidence >= 0 && min_confidence < 1), "solve: min_confidence must be in [0, 1), got {}",
              min_confidence);
  SF_THROW_IF(trans_iterations < 0, "solve: trans_iterations must be >= 0");
  SF_THROW_IF(fit_shape && !(shape_prior > 0), "solve: shape_prior must be > 0, got {}", shape_prior);
  SF_THROW_IF(pose_iterations < 0, "solve: pose_iterations must be >= 0, got {}", pose_iterations);
  SF_THROW_IF(!(pose_prior >= 0), "solve: pose_prior must be >= 0 (0 = adaptive), got {}", pose_prior);
}

namespace runtime {
namespace {

constexpr int64_t kBodyJoints = 22;  // SMPL+H root to wrists; 22.. are the fingers

class StageClock {
 public:
  explicit StageClock(SolveOutput& out) : out_(out), last_(std::chrono::steady_clock::now()) {}
  // Adds the time since the last call to `stage` (a stage that runs twice, the root fit, is summed).
  void lap(const char* stage) {
    const auto now = std::chrono::steady_clock::now();
    const double sec = std::chrono::duration<double>(now - last_).count();
    last_ = now;
    for (auto& [name, s] : out_.stage_seconds)
      if (name == stage) return void(s += sec);
    out_.stage_seconds.emplace_back(stage, sec);
  }

 private:
  SolveOutput& out_;
  std::chrono::steady_clock::time_point last_;
};

}  // namespace

Solver::Solver(const WeightsFile& w, const BodyArrays& body, const std::string& weights_path) : meta_(w.meta) {
  check_weights_compatible(meta_, body, weights_path);
  SF_THROW_IF(body.J != 52, "solve: the mirror test needs an SMPL+H skeleton (52 joints), body '{}' has {}",
              body.name, body.J);
  network_ = std::make_unique<Network>(meta_.options, meta_.parents, w.arrays, weights_path);
  body_ = std::make_unique<KeypointBody>(body, meta_.layout);
  keypoint_flip_ = get_layout(meta_.layout).flip_permutation();
}

Solver::~Solver() = default;

SolveOutput Solver::solve(std::vector<float> keypoints_vec, std::vector<float> confidence_vec, int64_t K_in,
                          const std::string& layout, const SolveSettings& opt) const {
  opt.validate();
  SF_THROW_IF(K_in < 1 || confidence_vec.size() % K_in != 0 || keypoints_vec.size() != confidence_vec.size() * 3,
              "solve: keypoints ({} values) and confidence ({} values) do not make [F, K = {}, 3] and [F, K]",
              keypoints_vec.size(), confidence_vec.size(), K_in);
  const int64_t F = static_cast<int64_t>(confidence_vec.size()) / K_in;
  const float* keypoints_in = keypoints_vec.data();
  const float* confidence_in = confidence_vec.data();
  SF_THROW_IF(opt.vertices, "solve: the LibTorch-free path does not write vertices");
  const auto& model_layout = get_layout(meta_.layout);
  const int64_t K = model_layout.size(), J = body_->num_joints(), S = meta_.options.num_betas;
  // Input keypoint of each model keypoint (-1: the input lacks it).
  std::vector<int> source(K);
  if (layout != model_layout.name) {
    source = layout_mapping(get_layout(layout), model_layout);
    const int64_t found = std::count_if(source.begin(), source.end(), [](int m) { return m >= 0; });
    SF_THROW_IF(found == 0, "solve: layout '{}' shares no keypoint with the weights' layout '{}'", layout,
                model_layout.name);
    log_info(fmt::format("solve: mapping '{}' onto '{}' ({} of {} keypoints present)", layout, model_layout.name,
                         found, K));
  } else {
    SF_THROW_IF(K_in != K, "solve: layout '{}' has {} keypoints but the input has {}", layout, K, K_in);
    for (int64_t k = 0; k < K; ++k) source[k] = static_cast<int>(k);
  }
  // kp [F, K, 3] (0 where missing), vis [F, K], weight [F, K] = confidence where visible.
  std::vector<float> kp(F * K * 3, 0.0f), weight(F * K, 0.0f);
  std::vector<uint8_t> vis(F * K, 0);
  SolveOutput r;
  r.frames = F, r.joints = J, r.betas = S;
  r.visible_count.assign(F, 0);
#pragma omp parallel for schedule(static)
  for (int64_t f = 0; f < F; ++f) {
    for (int64_t k = 0; k < K; ++k) {
      const int s = source[k];
      if (s < 0) continue;
      const float* p = keypoints_in + (f * K_in + s) * 3;
      const float c = confidence_in[f * K_in + s];
      if (!(c > opt.min_confidence) || !std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) continue;
      vis[f * K + k] = 1;
      weight[f * K + k] = c;
      for (int d = 0; d < 3; ++d) kp[(f * K + k) * 3 + d] = p[d];
      ++r.visible_count[f];
    }
  }
  std::vector<float>().swap(keypoints_vec);  // the input is in kp / weight now
  std::vector<float>().swap(confidence_vec);
  const int64_t empty = std::count(r.visible_count.begin(), r.visible_count.end(), 0);
  if (empty > 0)
    log_warn(fmt::format("solve: {} of {} frames have no visible keypoint (their pose is the mean pose)", empty, F));

  StageClock clock(r);
  // 2. The network, in batches of opt.batch frames (predict() spreads each batch over the threads).
  std::vector<float> rotations(F * J * 9);  // [F, J, 3, 3]
  r.betas_per_frame.resize(F * S);
  for (int64_t s = 0; s < F; s += opt.batch) {
    const int64_t n = std::min(F, s + opt.batch) - s;
    predict(*network_, n, kp.data() + s * K * 3, vis.data() + s * K, keypoint_flip_, opt.mirror_test,
            rotations.data() + s * J * 9, r.betas_per_frame.data() + s * S);
  }
  // 3. The network's betas, averaged over frames weighted by their visible keypoints.
  std::vector<float> betas(S, 0.0f);
  {
    std::vector<double> sum(S, 0.0);
    double total = 0;
    for (int64_t f = 0; f < F; ++f) {
      total += r.visible_count[f];
      for (int64_t i = 0; i < S; ++i) sum[i] += static_cast<double>(r.betas_per_frame[f * S + i]) * r.visible_count[f];
    }
    for (int64_t i = 0; i < S; ++i) betas[i] = static_cast<float>(sum[i] / std::max(total, 1.0));
  }
  clock.lap("network");
  // 4. Each frame's root motion, the sequence's shape on those roots, the root motion again for that shape.
  RootFitOptions rf;
  rf.rotate = opt.refine_root;
  rf.reweightings = opt.trans_iterations;
  auto set_root = [&](const RootFit& root) {
    for (int64_t f = 0; f < F; ++f) std::copy_n(root.root.data() + f * 9, 9, rotations.data() + f * J * 9);
  };
  RootFit root = fit_root(*body_, F, rotations.data(), betas, kp.data(), weight.data(), rf);
  if (opt.fit_shape) {
    clock.lap("root fit");
    set_root(root);
    ShapeFitOptions sf;
    sf.prior = opt.shape_prior;
    sf.reweightings = opt.trans_iterations;
    betas = fit_sequence_betas(*body_, F, rotations.data(), kp.data(), weight.data(), betas, sf);
    clock.lap("shape fit");
    root = fit_root(*body_, F, rotations.data(), betas, kp.data(), weight.data(), rf);
  }
  set_root(root);
  std::vector<float> trans = std::move(root.trans);  // [F, 3]
  clock.lap("root fit");
  // 5. The pose refinement; answer_kp [F, K, 3] = the answer's keypoints.
  std::vector<float> answer_kp;
  const KeypointSkinning skin = body_->skinning(betas);
  if (opt.pose_iterations > 0) {
    PoseRefineOptions pr;
    pr.iterations = opt.pose_iterations;
    pr.adaptive_prior = opt.pose_prior == 0;
    if (!pr.adaptive_prior) pr.prior = opt.pose_prior;
    pr.joints = opt.refine_hands ? J : kBodyJoints;
    PoseRefine refined = refine_pose_in_place(*body_, F, rotations.data(), betas, kp.data(), weight.data(), pr);
    trans = std::move(refined.trans);
    answer_kp = std::move(refined.keypoints);
    r.noise_m = refined.noise_m;
  } else {
    answer_kp.resize(F * K * 3);
    body_->pose(F, rotations.data(), skin, nullptr, answer_kp.data());
#pragma omp parallel for schedule(static)
    for (int64_t f = 0; f < F; ++f)
      for (int64_t k = 0; k < K; ++k)
        for (int d = 0; d < 3; ++d) answer_kp[(f * K + k) * 3 + d] += trans[f * 3 + d];
  }
  clock.lap("pose refinement");
  // 6. The keypoint error per frame; then, with the keypoints freed, axis-angle poses and the posed joints (trans
  // added).
  r.keypoint_error.resize(F);
#pragma omp parallel for schedule(static)
  for (int64_t f = 0; f < F; ++f) {
    double sum = 0;
    int n = 0;
    for (int64_t k = 0; k < K; ++k) {
      if (!vis[f * K + k]) continue;
      const float* a = answer_kp.data() + (f * K + k) * 3;
      const float* y = kp.data() + (f * K + k) * 3;
      sum += std::sqrt(double(a[0] - y[0]) * (a[0] - y[0]) + double(a[1] - y[1]) * (a[1] - y[1]) +
                       double(a[2] - y[2]) * (a[2] - y[2]));
      ++n;
    }
    r.keypoint_error[f] = n > 0 ? static_cast<float>(sum / n) : std::numeric_limits<float>::quiet_NaN();
  }
  std::vector<float>().swap(answer_kp);
  std::vector<float>().swap(kp);
  std::vector<float>().swap(weight);
  std::vector<uint8_t>().swap(vis);
  r.poses.resize(F * J * 3);
  r.joint_positions.resize(F * J * 3);
  body_->pose(F, rotations.data(), skin, r.joint_positions.data(), nullptr);
#pragma omp parallel for schedule(static)
  for (int64_t f = 0; f < F; ++f) {
    for (int64_t j = 0; j < J; ++j) {
      const Eigen::Map<const Eigen::Matrix<float, 3, 3, Eigen::RowMajor>> R(rotations.data() + (f * J + j) * 9);
      const Vec3 aa = matrix_to_axis_angle(R.cast<double>());
      for (int d = 0; d < 3; ++d) r.poses[(f * J + j) * 3 + d] = aa[d];
      for (int d = 0; d < 3; ++d) r.joint_positions[(f * J + j) * 3 + d] += trans[f * 3 + d];
    }
  }
  r.shape.assign(betas.begin(), betas.end());
  r.trans = std::move(trans);
  clock.lap("output");
  return r;
}

}  // namespace runtime
}  // namespace skelformer
