// Pose statistics and the synthetic pose source of the training data (paper Sec. 3.4), for SMPL+H (52 joints):
// the mean pose Theta_m, per-joint limits, random body and hand poses.
#pragma once

#include <ATen/Tensor.h>

#include <cstdint>

#include "skelformer/ik/mirroring.h"

namespace skelformer {

/// Mean pose Theta_m by per-joint quaternion averaging (Markley et al.): rotations [N, J, 3, 3] -> [J, 3, 3].
/// Callers pass the data with its mirrored copy so that the mean is left/right symmetric.
at::Tensor mean_pose(const at::Tensor& rotations);

/// Symmetric per-joint limits of the synthetic source, as XYZ Euler ranges (radians) in SMPL's local frames:
/// [52, 3, 2] (min, max). Right-side joints are the mirror of the left ones (y and z negated).
at::Tensor smplh_joint_limits();

/// Random body poses within the joint limits (uniform per Euler angle, applied as Rx Ry Rz), root = identity,
/// with natural hands (random_hand_poses): [n, 52, 3, 3] float32. rest_joints [52, 3] is the body's rest
/// skeleton (for the finger axes). Uses the global LibTorch generator (seed with torch::manual_seed).
at::Tensor random_body_poses(int64_t n, const at::Tensor& rest_joints);

/// Random natural hand poses for both hands: a shared grip in [-0.15, 1] (slight hyperextension to a fist) with
/// per-finger variation, curl spread over the three finger joints (up to 80/100/70 degrees), a small knuckle
/// spread, and the thumb curling towards the palm. Flexion axes come from the rest skeleton: for a finger bone d
/// and the palm normal n = -y (SMPL's rest hands are palm down), axis = normalize(d x n).
/// rest_joints [52, 3] -> [n, 30, 3, 3] float32 local rotations of SMPL+H joints 22..51.
at::Tensor random_hand_poses(int64_t n, const at::Tensor& rest_joints);

/// Euler XYZ (radians) [..., 3] -> Rx(a) Ry(b) Rz(c) [..., 3, 3].
at::Tensor euler_xyz_to_matrix(const at::Tensor& angles);

}  // namespace skelformer
