// Posing an SMPL-family body: shape blend shapes, forward kinematics and linear blend skinning (SMPL's LBS),
// batched over frames in LibTorch. Differentiable w.r.t. rotations, betas and translation; runs on the device and
// in the dtype (float32 or float64) of the pose input. Model tensors on another device/dtype are converted on each
// call, so move the model once with BodyModel::to(device) when calling in a loop.
//
// Batch dims: rotations [..., J, 3, 3] and poses [..., 3J'] may have any number of leading dims (flattened to B
// inside, restored on the outputs; "B" below stands for them). betas [..., S'] and trans [..., 3] have the same
// leading dims, or none ([S'] / [3]) to share one value across the batch.
//
// The model (SMPL convention), for betas b, local rotations R_j (parent_from_joint), translation t:
//   v_shaped = v_template + shapedirs . b                               [V, 3]
//   J_rest   = J_regressor @ v_shaped                                   [J, 3]
//   v_posed  = v_shaped + posedirs . vec(R_j - I, j = 1..J-1)           (pose blend shapes, switchable)
//   G_j      = G_parent(j) [R_j | J_rest_j - J_rest_parent(j)]          world_from_joint, root: [R_0 | J_rest_0]
//   v        = sum_j weights[v, j] G_j [I | -J_rest_j] v_posed + t
#pragma once

#include <ATen/Tensor.h>

#include <string>

#include "skelformer/body/body_model.h"

namespace skelformer {

struct BodyOutput {
  at::Tensor joints;       // [B, J, 3]  posed joint positions (world, metres, with trans)
  at::Tensor vertices;     // [B, V, 3]  posed vertices (undefined when ForwardOptions::vertices = false)
  at::Tensor transforms;   // [B, J, 4, 4] world_from_joint rigid transforms of the posed skeleton (with trans)
  at::Tensor rest_joints;  // [B, J, 3]  J(beta) at rest (model frame, without trans)
};

struct ForwardOptions {
  bool pose_blendshapes = true;  // add posedirs . (R - I); off gives plain LBS
  bool vertices = true;          // false: joints and transforms only (skips skinning)
};

/// betas [..., S'] (S' <= S) -> [..., S] zero-padded. S' > S is an Error (never truncated). Undefined -> [1, S]
/// zeros. `context` names the caller in errors.
at::Tensor pad_betas(const BodyModel& m, const at::Tensor& betas, const std::string& context);

/// betas [B, S'] (S' <= S, zero-padded) -> rest joints [B, J, 3] (model frame, metres).
at::Tensor rest_joints(const BodyModel& m, const at::Tensor& betas);
/// betas [B, S'] -> rest-pose vertices v_template + shapedirs . betas [B, V, 3].
at::Tensor shaped_vertices(const BodyModel& m, const at::Tensor& betas);

/// rotations [B, J, 3, 3] local (parent_from_joint; joint 0 world_from_root), betas [B, S'] or [S'],
/// trans [B, 3], [3] or undefined (zero) -> BodyOutput.
BodyOutput forward(const BodyModel& m, const at::Tensor& rotations, const at::Tensor& betas,
                   const at::Tensor& trans, const ForwardOptions& opt = {});

/// poses [B, 3J'] axis-angle (radians), AMASS layout: root, then the joints in model order, 3 values each.
/// J' = the model's J, or a known family layout converted to the model's family (convert_poses): 72 (SMPL),
/// 156 (SMPL+H, AMASS), 165 (SMPL-X). Then as forward().
BodyOutput forward_axis_angle(const BodyModel& m, const at::Tensor& poses, const at::Tensor& betas,
                              const at::Tensor& trans, const ForwardOptions& opt = {});

/// The joints [B, J, 3] of forward_axis_angle (poses [B, 3J'], betas [S'], [1, S'] or [B, S'], trans [B, 3], [3]
/// or undefined), computed `batch` frames at a time into the result: the forward pass's workspace (transforms
/// [batch, J, 4, 4], the kinematic chain) stays one batch's whatever B, where over every frame of a long motion at
/// once it was 30-40 kB per frame. Each frame's joints are those of one call over all frames. No gradient.
at::Tensor joints_axis_angle(const BodyModel& m, const at::Tensor& poses, const at::Tensor& betas,
                             const at::Tensor& trans, bool pose_blendshapes = true, int64_t batch = 1024);

/// The family whose pose vector has `width` = 3J values (72, 156, 165); throws Error for other widths.
BodyFamily pose_family_of_width(int64_t width);

/// Converts axis-angle pose vectors between families: poses [..., 3 J_from] -> [..., 3 J_to].
/// Body joints 0..21 are shared. SMPL's 22/23 (hand) and SMPL-X's 22..24 (jaw, eyes) have no counterpart in
/// SMPL+H and are dropped; joints missing in the target are zero (rest). SMPL+H 22..51 <-> SMPL-X 25..54 (same
/// finger order).
at::Tensor convert_poses(const at::Tensor& poses, BodyFamily from, BodyFamily to);

/// poses [B, 3J'] (as forward_axis_angle) -> local rotation matrices [B, J, 3, 3] for model m.
at::Tensor poses_to_rotations(const BodyModel& m, const at::Tensor& poses);

/// vertices [B, V, 3] -> keypoints [B, K, 3] with m.keypoint_regressors.at(layout). Throws Error listing the
/// model's layouts when `layout` is absent.
at::Tensor regress_keypoints(const BodyModel& m, const std::string& layout, const at::Tensor& vertices);

/// Signed volume enclosed by a closed mesh (m^3; positive for counter-clockwise faces seen from outside):
/// vertices [B, V, 3], faces [F, 3] int64 -> [B].
at::Tensor mesh_volume(const at::Tensor& vertices, const at::Tensor& faces);

}  // namespace skelformer
