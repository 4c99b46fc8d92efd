// A compact differentiable body forward for training: the joints, the keypoints of one layout and a subset of
// the vertices, without skinning the whole mesh. Same model as body.h's forward() (SMPL's LBS, pose blend
// shapes included when the model has non-zero posedirs); checked against it in body_subset_test.cpp.
//
// The kept vertices are the support of the layout's keypoint regressor (so keypoints are exact) followed by
// `loss_vertices` vertices spread over the mesh (every (V / n)-th vertex) for the vertex loss.
#pragma once

#include <ATen/Tensor.h>

#include <string>
#include <vector>

#include "skelformer/body/body_model.h"

namespace skelformer {

struct BodySubsetOutput {
  at::Tensor joints;     // [B, J, 3] posed joints (trans = 0: the root joint sits at J_rest(0))
  at::Tensor keypoints;  // [B, K, 3] keypoints of the layout
  at::Tensor vertices;   // [B, n, 3] the loss vertices
  at::Tensor global_rotations;  // [B, J, 3, 3] world_from_joint rotations
};

/// How each joint carries each keypoint, for one shape and without pose blend shapes (for Jacobians): the
/// posed keypoint is sum_j ( G_j parts[k, j] + amount[k, j] (t_j - G_j rest_joints[j]) ), with G_j, t_j joint
/// j's world rotation and position.
struct KeypointSkinning {
  at::Tensor rest_joints;  // [J, 3]
  at::Tensor parts;        // [K, J, 3] sum_v kpreg[k, v] weight[v, j] v_rest(b)[v]
  at::Tensor amount;       // [K, J] sum_v kpreg[k, v] weight[v, j]
};

class BodySubset {
 public:
  /// loss_vertices <= 0 or >= V keeps every vertex for the loss. Throws Error when `layout` has no regressor.
  BodySubset(const BodyModel& m, const std::string& layout, int64_t loss_vertices);

  /// rotations [B, J, 3, 3] local, betas [B, S'] (S' <= S) -> output (float32/64 as the rotations).
  BodySubsetOutput forward(const at::Tensor& rotations, const at::Tensor& betas) const;

  /// betas [S'] (S' <= S) -> the keypoints' skinning for that shape (float32, on the subset's device).
  KeypointSkinning keypoint_skinning(const at::Tensor& betas) const;

  /// Many poses of one shape, for the fits after the network: rotations [B, J, 3, 3] local, `betas` [S'] and
  /// `skin` = keypoint_skinning(betas) -> joints, keypoints and global rotations (no vertices). Without pose
  /// correctives (the default body) the keypoints come from `skin` (a [B*3, 3J] x [3J, K] product instead of
  /// skinning every support vertex: the same values up to rounding); with them this is forward().
  BodySubsetOutput forward_one_shape(const at::Tensor& rotations, const at::Tensor& betas,
                                     const KeypointSkinning& skin) const;

  bool has_pose_correctives() const { return posedirs_.defined(); }

  /// Moves every array to `device`.
  void to(at::Device device);

  int64_t num_joints() const { return static_cast<int64_t>(parents_.size()); }
  const std::vector<int64_t>& parents() const { return parents_; }
  int64_t num_loss_vertices() const { return loss_index_.size(0); }
  /// [n] indices of the loss vertices in the full mesh.
  const at::Tensor& loss_vertex_index() const { return loss_vertex_ids_; }
  const at::Tensor& rest_joint_template() const { return joint_template_; }

 private:
  std::vector<int64_t> parents_;
  at::Tensor joint_template_;  // [J, 3]
  at::Tensor joint_dirs_;      // [J, 3, S]
  at::Tensor v_template_;      // [Vs, 3]
  at::Tensor shapedirs_;       // [Vs, 3, S]
  at::Tensor posedirs_;        // [Vs * 3, 9(J-1)] or undefined (all zero)
  at::Tensor weights_;         // [Vs, J]
  at::Tensor kpreg_;           // [K, Vs]
  at::Tensor loss_index_;      // [n] positions of the loss vertices in the subset
  at::Tensor loss_vertex_ids_; // [n] their indices in the full mesh
};

}  // namespace skelformer
