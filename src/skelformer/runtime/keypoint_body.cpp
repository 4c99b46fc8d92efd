// KeypointBody: see keypoint_body.h. The body's arrays are reduced once to what the keypoints of one layout need:
// the rest joints' template and shape basis, and per (keypoint, joint) pair the skinned part for betas = 0 and its
// shape basis (so a shape's KeypointSkinning is a small affine map of the betas).
#include "skelformer/runtime/keypoint_body.h"

#include <cmath>

#include "skelformer/core/check.h"

namespace skelformer::runtime {
namespace {

void check_size(const char* name, size_t have, int64_t expected, const char* shape) {
  SF_THROW_IF(static_cast<int64_t>(have) != expected, "KeypointBody: body array {} has {} values, expected {} = {}",
              name, have, expected, shape);
}

}  // namespace

KeypointBody::KeypointBody(const BodyArrays& b, const std::string& layout)
    : layout_(layout), J_(b.J), S_(b.S), parents_(b.parents) {
  auto it = b.keypoint_regressors.find(layout);
  if (it == b.keypoint_regressors.end()) {
    std::string have;
    for (const auto& [name, r] : b.keypoint_regressors) have += (have.empty() ? "" : ", ") + name;
    SF_THROW("body '{}' has no keypoint regressor for layout '{}' (it has: {})", b.name, layout,
             have.empty() ? "none" : have);
  }
  const int64_t V = b.V, J = b.J, S = b.S;
  SF_THROW_IF(V < 1 || J < 1 || S < 0, "KeypointBody: body '{}' has V = {}, J = {}, S = {}; expected V, J >= 1",
              b.name, V, J, S);
  check_size("v_template", b.v_template.size(), V * 3, "[V, 3]");
  check_size("shapedirs", b.shapedirs.size(), V * 3 * S, "[V, 3, S]");
  check_size("J_regressor", b.J_regressor.size(), J * V, "[J, V]");
  check_size("weights", b.weights.size(), V * J, "[V, J]");
  check_size("parents", b.parents.size(), J, "[J]");
  if (!b.posedirs.empty()) check_size("posedirs", b.posedirs.size(), V * 3 * 9 * (J - 1), "[V, 3, 9 (J - 1)]");
  SF_THROW_IF(parents_[0] != -1, "KeypointBody: parents[0] = {}, expected -1", parents_[0]);
  for (int64_t j = 1; j < J; ++j)
    SF_THROW_IF(parents_[j] < 0 || parents_[j] >= j, "KeypointBody: parents[{}] = {}, expected 0..{}", j,
                parents_[j], j - 1);
  const auto& kpreg = it->second.matrix;
  SF_THROW_IF(kpreg.empty() || kpreg.size() % V != 0,
              "KeypointBody: the regressor of layout '{}' has {} values, expected [K, V = {}]", layout, kpreg.size(), V);
  K_ = static_cast<int64_t>(kpreg.size()) / V;
  const int64_t K = K_;

  joint_template_.assign(J * 3, 0.0);
  joint_dirs_.assign(J * 3 * S, 0.0);
  for (int64_t j = 0; j < J; ++j)
    for (int64_t v = 0; v < V; ++v) {
      const double r = b.J_regressor[j * V + v];
      if (r == 0) continue;
      for (int c = 0; c < 3; ++c) {
        joint_template_[j * 3 + c] += r * b.v_template[v * 3 + c];
        for (int64_t s = 0; s < S; ++s) joint_dirs_[(j * 3 + c) * S + s] += r * b.shapedirs[(v * 3 + c) * S + s];
      }
    }

  // The regressor's support (vertices some keypoint uses), ascending as in BodySubset.
  std::vector<int64_t> support;
  for (int64_t v = 0; v < V; ++v) {
    bool used = false;
    for (int64_t k = 0; k < K && !used; ++k) used = kpreg[k * V + v] != 0;
    if (used) support.push_back(v);
  }
  Vk_ = static_cast<int64_t>(support.size());

  // Pairs: a joint carries a keypoint when some support vertex of the keypoint has a weight on the joint.
  pair_start_.assign(1, 0);
  std::vector<double> dirs(3 * S);
  for (int64_t k = 0; k < K; ++k) {
    for (int64_t j = 0; j < J; ++j) {
      double amount = 0;
      Vec3 part = Vec3::Zero();
      std::fill(dirs.begin(), dirs.end(), 0.0);
      bool carried = false;
      for (int64_t v : support) {
        const double rw = double(kpreg[k * V + v]) * double(b.weights[v * J + j]);
        if (rw == 0) continue;
        carried = true;
        amount += rw;
        for (int c = 0; c < 3; ++c) {
          part[c] += rw * b.v_template[v * 3 + c];
          for (int64_t s = 0; s < S; ++s) dirs[c * S + s] += rw * b.shapedirs[(v * 3 + c) * S + s];
        }
      }
      if (!carried) continue;
      pairs_.push_back({static_cast<int32_t>(k), static_cast<int32_t>(j)});
      pair_amount_.push_back(amount);
      pair_parts_.insert(pair_parts_.end(), part.data(), part.data() + 3);
      pair_part_dirs_.insert(pair_part_dirs_.end(), dirs.begin(), dirs.end());
    }
    pair_start_.push_back(static_cast<int64_t>(pairs_.size()));
  }

  bool correctives = false;
  for (float x : b.posedirs) correctives = correctives || x != 0;  // as BodyModel::has_pose_correctives
  if (!correctives) return;
  const int64_t P = 9 * (J - 1);
  support_template_.resize(Vk_ * 3);
  support_dirs_.resize(Vk_ * 3 * S);
  posedirs_.resize(Vk_ * 3 * P);
  support_weights_.resize(Vk_);
  regressor_.resize(K);
  for (int64_t i = 0; i < Vk_; ++i) {
    const int64_t v = support[i];
    for (int c = 0; c < 3; ++c) {
      support_template_[i * 3 + c] = b.v_template[v * 3 + c];
      for (int64_t s = 0; s < S; ++s) support_dirs_[(i * 3 + c) * S + s] = b.shapedirs[(v * 3 + c) * S + s];
      for (int64_t p = 0; p < P; ++p) posedirs_[(i * 3 + c) * P + p] = b.posedirs[(v * 3 + c) * P + p];
    }
    for (int64_t j = 0; j < J; ++j)
      if (b.weights[v * J + j] != 0) support_weights_[i].emplace_back(static_cast<int32_t>(j), b.weights[v * J + j]);
    for (int64_t k = 0; k < K; ++k)
      if (kpreg[k * V + v] != 0) regressor_[k].emplace_back(static_cast<int32_t>(i), kpreg[k * V + v]);
  }
}

void KeypointBody::check_betas(const std::vector<float>& betas, const char* fn) const {
  SF_THROW_IF(static_cast<int64_t>(betas.size()) > S_, "KeypointBody::{}: betas must have <= {} values, got {}", fn,
              S_, betas.size());
}

std::vector<float> KeypointBody::rest_joints(const std::vector<float>& betas) const {
  check_betas(betas, "rest_joints");
  const int64_t n = static_cast<int64_t>(betas.size());
  std::vector<float> out(J_ * 3);
  for (int64_t r = 0; r < J_ * 3; ++r) {
    double x = joint_template_[r];
    for (int64_t s = 0; s < n; ++s) x += joint_dirs_[r * S_ + s] * betas[s];
    out[r] = static_cast<float>(x);
  }
  return out;
}

KeypointSkinning KeypointBody::skinning(const std::vector<float>& betas) const {
  check_betas(betas, "skinning");
  const int64_t n = static_cast<int64_t>(betas.size());
  KeypointSkinning ks;
  ks.rest_joints = rest_joints(betas);
  ks.parts.assign(K_ * J_ * 3, 0.0f);
  ks.amount.assign(K_ * J_, 0.0f);
  for (size_t p = 0; p < pairs_.size(); ++p) {
    const int64_t kj = int64_t(pairs_[p].k) * J_ + pairs_[p].j;
    ks.amount[kj] = static_cast<float>(pair_amount_[p]);
    for (int c = 0; c < 3; ++c) {
      double x = pair_parts_[p * 3 + c];
      for (int64_t s = 0; s < n; ++s) x += pair_part_dirs_[(p * 3 + c) * S_ + s] * betas[s];
      ks.parts[kj * 3 + c] = static_cast<float>(x);
    }
  }
  if (has_pose_correctives()) {
    ks.support_vertices.resize(Vk_ * 3);
    for (int64_t r = 0; r < Vk_ * 3; ++r) {
      double x = support_template_[r];
      for (int64_t s = 0; s < n; ++s) x += support_dirs_[r * S_ + s] * betas[s];
      ks.support_vertices[r] = static_cast<float>(x);
    }
  }
  return ks;
}

FramePose KeypointBody::make_frame() const {
  FramePose f;
  f.G.resize(J_);
  f.joints.resize(J_);
  f.keypoints.resize(K_);
  f.offset.resize(J_);
  f.shape_scratch.resize(J_ * 3 * S_);
  if (has_pose_correctives()) {
    f.feature.resize(9 * (J_ - 1));
    f.corrected.resize(3 * Vk_);
  }
  return f;
}

void KeypointBody::pose_frame(const Mat3* R, const KeypointSkinning& skin, FramePose& out) const {
  const float* rest = skin.rest_joints.data();
  out.G[0] = R[0];
  out.joints[0] = vec3_from(rest);
  for (int64_t j = 1; j < J_; ++j) {
    const int64_t p = parents_[j];
    out.G[j] = out.G[p] * R[j];
    out.joints[j] = out.joints[p] + out.G[p] * (vec3_from(rest + 3 * j) - vec3_from(rest + 3 * p));
  }
  for (int64_t j = 0; j < J_; ++j) out.offset[j] = out.joints[j] - out.G[j] * vec3_from(rest + 3 * j);
  if (has_pose_correctives()) {
    keypoints_from_vertices(R, skin, out);
    return;
  }
  for (int64_t k = 0; k < K_; ++k) {
    Vec3 x = Vec3::Zero();
    for (int64_t p = pair_start_[k]; p < pair_start_[k + 1]; ++p) {
      const int64_t j = pairs_[p].j, kj = int64_t(k) * J_ + j;
      x += out.G[j] * vec3_from(skin.parts.data() + 3 * kj) + double(skin.amount[kj]) * out.offset[j];
    }
    out.keypoints[k] = x;
  }
}

// BodySubset::forward's path: v = v_rest(b) + posedirs . vec(R_j - I, j >= 1), skinned with the transforms
// x -> G_j x + offset_j blended by the LBS weights, then regressed.
void KeypointBody::keypoints_from_vertices(const Mat3* R, const KeypointSkinning& skin, FramePose& out) const {
  for (int64_t j = 1; j < J_; ++j)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) out.feature[(j - 1) * 9 + r * 3 + c] = float(R[j](r, c) - (r == c ? 1.0 : 0.0));
  const int64_t P = 9 * (J_ - 1);
  using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::Map<Eigen::VectorXf>(out.corrected.data(), 3 * Vk_).noalias() =
      Eigen::Map<const RowMatrix>(posedirs_.data(), 3 * Vk_, P) * Eigen::Map<const Eigen::VectorXf>(out.feature.data(), P);
  for (int64_t k = 0; k < K_; ++k) {
    Vec3 x = Vec3::Zero();
    for (const auto& [i, reg] : regressor_[k]) {
      Mat3 Tr = Mat3::Zero();
      Vec3 Tt = Vec3::Zero();
      for (const auto& [j, w] : support_weights_[i]) {
        Tr += w * out.G[j];
        Tt += w * out.offset[j];
      }
      const Vec3 v = vec3_from(skin.support_vertices.data() + 3 * i) + vec3_from(out.corrected.data() + 3 * i);
      x += reg * (Tr * v + Tt);
    }
    out.keypoints[k] = x;
  }
}

void KeypointBody::keypoint_shape_jacobian(FramePose& pose, int64_t n, double* out) const {
  SF_THROW_IF(n < 0 || n > S_, "KeypointBody::keypoint_shape_jacobian: num_betas must be in [0, {}], got {}", S_, n);
  // The rest joints' directions posed by forward kinematics (linear in them): d t_j [J, 3, n].
  double* dt = pose.shape_scratch.data();
  auto dir = [&](int64_t j, int c, int64_t s) { return joint_dirs_[(j * 3 + c) * S_ + s]; };
  for (int c = 0; c < 3; ++c)
    for (int64_t s = 0; s < n; ++s) dt[c * n + s] = dir(0, c, s);
  for (int64_t j = 1; j < J_; ++j) {
    const int64_t p = parents_[j];
    const Mat3& Gp = pose.G[p];
    for (int64_t s = 0; s < n; ++s) {
      const Vec3 d(dir(j, 0, s) - dir(p, 0, s), dir(j, 1, s) - dir(p, 1, s), dir(j, 2, s) - dir(p, 2, s));
      const Vec3 x = Gp * d;
      for (int c = 0; c < 3; ++c) dt[(j * 3 + c) * n + s] = dt[(p * 3 + c) * n + s] + x[c];
    }
  }
  std::fill(out, out + K_ * 3 * n, 0.0);
  for (int64_t k = 0; k < K_; ++k)
    for (int64_t p = pair_start_[k]; p < pair_start_[k + 1]; ++p) {
      const int64_t j = pairs_[p].j;
      const double a = pair_amount_[p];
      const Mat3& G = pose.G[j];
      for (int64_t s = 0; s < n; ++s) {
        Vec3 d;
        for (int c = 0; c < 3; ++c) d[c] = pair_part_dirs_[(p * 3 + c) * S_ + s] - a * dir(j, c, s);
        const Vec3 x = G * d;
        for (int c = 0; c < 3; ++c) out[(k * 3 + c) * n + s] += x[c] + a * dt[(j * 3 + c) * n + s];
      }
    }
}

void KeypointBody::pose(int64_t B, const float* rotations, const KeypointSkinning& skin, float* joints,
                        float* keypoints) const {
  SF_THROW_IF(B < 0, "KeypointBody::pose: B must be >= 0, got {}", B);
  SF_THROW_IF(static_cast<int64_t>(skin.rest_joints.size()) != J_ * 3 ||
                  static_cast<int64_t>(skin.amount.size()) != K_ * J_ ||
                  (has_pose_correctives() && static_cast<int64_t>(skin.support_vertices.size()) != Vk_ * 3),
              "KeypointBody::pose: the skinning is not this body's (J = {}, K = {})", J_, K_);
#pragma omp parallel
  {
    FramePose f = make_frame();
    std::vector<Mat3> R(J_);
#pragma omp for schedule(static)
    for (int64_t b = 0; b < B; ++b) {
      for (int64_t j = 0; j < J_; ++j) R[j] = mat3_from(rotations + (b * J_ + j) * 9);
      pose_frame(R.data(), skin, f);
      if (joints)
        for (int64_t j = 0; j < J_; ++j)
          for (int c = 0; c < 3; ++c) joints[(b * J_ + j) * 3 + c] = static_cast<float>(f.joints[j][c]);
      if (keypoints)
        for (int64_t k = 0; k < K_; ++k)
          for (int c = 0; c < 3; ++c) keypoints[(b * K_ + k) * 3 + c] = static_cast<float>(f.keypoints[k][c]);
    }
  }
}

}  // namespace skelformer::runtime
