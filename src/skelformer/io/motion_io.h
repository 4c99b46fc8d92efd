// AMASS-format motion sequences (npz), read and written. The IK results npz of docs/architecture.md is an AMASS
// sequence plus per-frame betas, joints and optional vertices, so one struct serves both.
//
// Read (AMASS layouts):
//   poses            [F, 156] SMPL+H axis-angle (root 3 + 21 body joints 63 + 30 hand joints 90), radians;
//                    [F, 72] SMPL and [F, 165] SMPL-X are converted to SMPL+H (SMPL's hand joints 22/23 and
//                    SMPL-X's jaw/eyes have no SMPL+H counterpart and are dropped; missing fingers are zero).
//                    Files without `poses` but with `root_orient` [F,3], `pose_body` [F,63] and optional
//                    `pose_hand` [F,90] (AMASS SMPL-X "G" files) are assembled.
//   trans            [F, 3] metres (zeros when absent)
//   betas            [S], [1, S] or [F, S] (S kept as stored: never truncated or padded here; [F, S] is averaged
//                    into `betas` and kept in `betas_per_frame`; [0] when absent, and then not written)
//   mocap_framerate  scalar fps (also `mocap_frame_rate`; 0 when absent)
//   gender           string (optional; "neutral" when absent)
//   fit_loss         scalar (optional): the residual of the SMPL fit that produced the file, as its source
//                    reports it (AIST++); NaN when absent. Read only, for filtering failed fits.
// Written (the IK results npz contract): poses [F,156] float64 (a sequence with has_finger_poses = false:
// root_orient [F,3] + pose_body [F,63] instead, so that it reads back without fingers), betas [S] float64, trans [F,3] float64,
// mocap_framerate float64, gender string, and when present betas_per_frame [F,S] float32, joints [F,J,3]
// float32, vertices [F,V,3] float32, keypoint_error [F] float32 (metres; NaN for a frame with no visible
// keypoint; the only member that may hold NaN).
#pragma once

#include <ATen/Tensor.h>

#include <limits>
#include <string>

#include "skelformer/core/npy.h"

namespace skelformer {

struct MotionSequence {
  at::Tensor poses;            // [F, 156] float64 SMPL+H axis-angle
  at::Tensor poses_as_stored;  // [F, 3J'] float64 the file's rows before conversion (72 | 156 | 165), for posing a
                               // model of the file's own family without losing SMPL's hand or SMPL-X's jaw/eye
                               // joints; read_amass_npz sets it, the writer ignores it (undefined: use poses)
  at::Tensor trans;            // [F, 3] float64 metres
  at::Tensor betas;            // [S] float64 (per sequence; S = 0: none stored)
  double fps = 0.0;            // mocap_framerate
  std::string gender = "neutral";
  double fit_loss = std::numeric_limits<double>::quiet_NaN();  // the source's fit residual (NaN: not stated)
  std::string source_layout = "smplh";  // "smpl" | "smplh" | "smplx": the pose layout in the file
  bool has_finger_poses = true;  // false when the file stores no finger rotations (SMPL rows, or split files
                                 // without pose_hand): the fingers in `poses` are then zeros, not a capture
  // IK results extras (undefined when absent):
  at::Tensor betas_per_frame;  // [F, S]
  at::Tensor joints;           // [F, J, 3] metres, world frame
  at::Tensor vertices;         // [F, V, 3] metres, world frame
  at::Tensor keypoint_error;   // [F] metres: mean distance of the answer's keypoints from the visible input ones

  int64_t num_frames() const { return poses.defined() ? poses.size(0) : 0; }
  /// Throws Error naming `what` when shapes disagree (see the header comment), or values are not finite.
  void validate(const std::string& what) const;
};

/// Reads an AMASS npz (see above); errors name the file and the member.
MotionSequence read_amass_npz(const std::string& path);
/// Writes the sequence (validated first) atomically, with the `extra` arrays beside its own (a key the sequence
/// writes itself is an Error).
void write_amass_npz(const std::string& path, const MotionSequence& m, Npz extra = {});

/// Converts axis-angle pose rows to SMPL+H: [F, 72 | 156 | 165] -> [F, 156] float64 (body.h's convert_poses).
/// `what` names the source.
at::Tensor poses_to_smplh(const at::Tensor& poses, const std::string& what);

}  // namespace skelformer
