// The keypoints and joints of an SMPL-family body for one keypoint layout, without LibTorch: the plain-Eigen
// counterpart of fit/body_subset.h's BodySubset (without loss vertices), for the fits after the network
// (runtime/fits.h). Same model as body/body.h (SMPL's LBS; pose blend shapes when the body has non-zero
// posedirs), same conventions: metres, rotations row-major [3, 3] acting on column vectors, local rotations
// parent_from_joint (joint 0: world_from_root), translation 0 (the root joint sits at its rest position).
//
// Without pose correctives (the default body) a keypoint is a fixed combination of its joints' transforms for one
// shape (KeypointSkinning):
//   kp_k = sum_j ( G_j parts[k, j] + amount[k, j] (t_j - G_j rest_j) )
// with G_j, t_j joint j's world rotation and position. With pose correctives the regressor's support vertices are
// posed (posedirs included) and regressed, as BodySubset::forward does.
//
// Arithmetic is in double (the torch code is float32); results agree to float rounding.
#pragma once

#include <Eigen/Dense>

#include <cstdint>
#include <string>
#include <vector>

#include "skelformer/io/body_arrays.h"
#include "skelformer/runtime/rotation3.h"  // Mat3, Vec3

// Only fixed-size Eigen types that need no alignment (Matrix3d, Vector3d) appear in this header: a dynamic Eigen
// array allocated in sf_runtime (compiled with -march=native, SKELFORMER_NATIVE_KERNELS) and freed in a caller
// compiled without it would pass between two different aligned allocators.

namespace skelformer::runtime {


/// How each joint carries each keypoint for one shape (see the file comment); dense like BodySubset's.
struct KeypointSkinning {
  std::vector<float> rest_joints;       // [J, 3]    J(b)
  std::vector<float> parts;             // [K, J, 3] sum_v kpreg[k, v] weight[v, j] v_rest(b)[v]
  std::vector<float> amount;            // [K, J]    sum_v kpreg[k, v] weight[v, j]
  std::vector<float> support_vertices;  // [Vk, 3]   v_rest(b) of the regressor's support; only with pose
                                        //           correctives (empty otherwise)
};

/// One posed frame (double), sized by KeypointBody::make_frame; reused across frames (no allocation per frame).
struct FramePose {
  std::vector<Mat3> G;          // [J] world_from_joint rotations
  std::vector<Vec3> joints;     // [J] posed joint positions t_j (trans 0)
  std::vector<Vec3> keypoints;  // [K] posed keypoints (trans 0)
  // Also kept: the offsets t_j - G_j rest_j [J]. Scratch: the shape Jacobian's FK [J, 3, S]; with pose
  // correctives, their feature vec(R_j - I) [9 (J - 1)] and the support vertices' corrections [3 Vk].
  std::vector<Vec3> offset;
  std::vector<double> shape_scratch;
  std::vector<float> feature, corrected;
};

/// A joint j that carries keypoint k: some support vertex of the keypoint's regressor has LBS weight on j.
struct KeypointPair {
  int32_t k, j;
};

class KeypointBody {
 public:
  /// Throws Error naming the array when `body`'s sizes disagree, and listing the body's layouts when `layout`
  /// has no keypoint regressor.
  KeypointBody(const BodyArrays& body, const std::string& layout);

  int64_t num_joints() const { return J_; }
  int64_t num_keypoints() const { return K_; }
  int64_t num_betas() const { return S_; }
  const std::string& layout() const { return layout_; }
  const std::vector<int64_t>& parents() const { return parents_; }
  bool has_pose_correctives() const { return !posedirs_.empty(); }

  /// betas [S'] (S' <= S, zero-padded) -> rest joints J(b) [J, 3]. Throws Error when S' > S.
  std::vector<float> rest_joints(const std::vector<float>& betas) const;
  /// betas [S'] (S' <= S, zero-padded) -> that shape's KeypointSkinning.
  KeypointSkinning skinning(const std::vector<float>& betas) const;

  /// B poses of the shape of `skin` (= skinning(betas)): rotations [B, J, 3, 3] local -> joints [B, J, 3] and
  /// keypoints [B, K, 3] (trans 0); either output may be null. Parallel over the poses (OpenMP).
  void pose(int64_t B, const float* rotations, const KeypointSkinning& skin, float* joints, float* keypoints) const;

  // ---- One frame at a time, for the fits (runtime/fits.cpp) ----

  /// A FramePose sized for this body (one per thread).
  FramePose make_frame() const;
  /// rotations [J] local -> out.G, out.joints, out.keypoints (and out.offset) for the shape of `skin`.
  void pose_frame(const Mat3* rotations, const KeypointSkinning& skin, FramePose& out) const;
  /// The posed keypoints' derivative w.r.t. the first `num_betas` betas at the world rotations of `pose`
  /// (pose_frame's G; exact: the keypoints are affine in the betas for fixed rotations, pose correctives aside
  /// since they do not depend on the betas) -> out [K, 3, num_betas] row-major. Uses pose.shape_scratch.
  void keypoint_shape_jacobian(FramePose& pose, int64_t num_betas, double* out) const;

  /// The pairs sorted by keypoint then joint; the pairs of keypoint k are [pair_start()[k], pair_start()[k + 1]).
  const std::vector<KeypointPair>& pairs() const { return pairs_; }
  const std::vector<int64_t>& pair_start() const { return pair_start_; }

 private:
  void check_betas(const std::vector<float>& betas, const char* fn) const;
  void keypoints_from_vertices(const Mat3* rotations, const KeypointSkinning& skin, FramePose& out) const;

  std::string layout_;
  int64_t J_ = 0, K_ = 0, S_ = 0, Vk_ = 0;
  std::vector<int64_t> parents_;
  std::vector<double> joint_template_;  // [J, 3]    J_regressor @ v_template
  std::vector<double> joint_dirs_;      // [J, 3, S] J_regressor @ shapedirs
  std::vector<KeypointPair> pairs_;
  std::vector<int64_t> pair_start_;     // [K + 1]
  std::vector<double> pair_parts_;      // [Np, 3]    parts[k, j] for betas = 0
  std::vector<double> pair_part_dirs_;  // [Np, 3, S] d parts[k, j] / d betas
  std::vector<double> pair_amount_;     // [Np]
  // Pose correctives only: the support's rest vertices and shape basis, correctives, LBS weights, regressor.
  std::vector<double> support_template_;  // [Vk, 3]
  std::vector<double> support_dirs_;      // [Vk, 3, S]
  std::vector<float> posedirs_;            // [3 Vk, 9 (J - 1)] row-major
  std::vector<std::vector<std::pair<int32_t, double>>> support_weights_;  // [Vk] (joint, weight), non-zero
  std::vector<std::vector<std::pair<int32_t, double>>> regressor_;        // [K] (support vertex, weight)
};

}  // namespace skelformer::runtime
