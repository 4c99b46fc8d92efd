// SMPL-family motion as BVH, for animation tools (Blender, MotionBuilder, game engines).
//
// The skeleton is the body's: one BVH joint per body joint, named by the family's joint names (`pelvis`,
// `left_hip`, ... `right_thumb3`), nested depth-first (children in index order), rest offsets from the sequence's
// own shape (J(betas)[j] - J(betas)[parent]), an End Site on every leaf (half its bone, along the bone). The root
// has zero OFFSET and channels "Xposition Yposition Zposition Zrotation Yrotation Xrotation": its position is the
// root joint's world position (J(betas)[0] + trans); every other joint has "Zrotation Yrotation Xrotation", so a
// joint's local rotation is Rz * Ry * Rx (intrinsic Z-Y-X, degrees), exactly the SMPL local rotation. Axes are
// the motion's own: `skelformer export` first moves it into the export frame (io/export_frame.h: +Y up, the feet on
// y = 0); the rest offsets are in SMPL's rest frame (Y up, facing +Z). Lengths in `units_per_metre` (100: cm).
// Read back by io/bvh_io.h's bvh_forward, the joints are the body's FK joints (tested to < 1e-4 m).
#pragma once

#include <ATen/Tensor.h>

#include <string>
#include <vector>

#include "skelformer/body/body_model.h"
#include "skelformer/io/bvh_io.h"
#include "skelformer/io/motion_io.h"

namespace skelformer {

struct BvhExportOptions {
  double units_per_metre = 100.0;  // 100 = centimetres (the BVH custom), 1 = metres
};

/// rotations [F, J, 3, 3] local, root_positions [F, 3] metres (the root joint's world position), rest_joints
/// [J, 3] metres, parents [J] (parents[j] < j), names [J], fps > 0 -> BVH motion (see above).
BvhMotion skeleton_motion_to_bvh(const at::Tensor& rotations, const at::Tensor& root_positions,
                                 const at::Tensor& rest_joints, const std::vector<int64_t>& parents,
                                 const std::vector<std::string>& names, double fps, const BvhExportOptions& options);

/// An AMASS / IK-results sequence on `body` (its family's joints; poses converted to it, betas padded): the
/// sequence's fps must be > 0.
BvhMotion motion_to_bvh(const MotionSequence& motion, const BodyModel& body, const BvhExportOptions& options);

/// Local rotations [..., 3, 3] -> intrinsic Z-Y-X Euler angles [..., 3] (z, y, x) in radians with
/// R = Rz(z) Ry(y) Rx(x); y in [-pi/2, pi/2], and at y = +-pi/2 (gimbal lock) z = 0.
at::Tensor matrix_to_euler_zyx(const at::Tensor& R);

}  // namespace skelformer
