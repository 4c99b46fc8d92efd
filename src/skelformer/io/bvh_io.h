// BVH motion files (Biovision hierarchy): the skeleton (joint names, parents, rest offsets, channel order, end
// sites) and the per-frame channel values, plus the batched forward kinematics of the file's own skeleton.
//
// Conventions of the parsed data:
//   - Offsets and positions are in the file's length units (multiply by a scale to get metres).
//   - Rotation channels are degrees in the file; local rotations are composed in the listed channel order, so
//     "Zrotation Yrotation Xrotation" gives parent_from_joint = Rz * Ry * Rx (acting on column vectors).
//   - A joint's world position = parent's world position + parent's world rotation * offset (+ its own position
//     channels, which BVH allows on any joint and which replace the offset).
// Retargeting onto the SMPL+H skeleton lives in the ik module (ik/bvh_retarget.h).
#pragma once

#include <ATen/Tensor.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace skelformer {

enum class BvhChannel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

struct BvhJoint {
  std::string name;
  int parent = -1;                      // index into BvhMotion::joints, -1 for the root
  std::array<double, 3> offset{};       // rest offset from the parent (file units)
  std::vector<BvhChannel> channels;     // in file order
  int channel_start = 0;                // index of this joint's first channel in a frame row
  bool has_end_site = false;
  std::array<double, 3> end_offset{};   // End Site offset (file units), when has_end_site
};

struct BvhMotion {
  std::vector<BvhJoint> joints;  // parents precede children (file order)
  double frame_time = 0.0;       // seconds per frame
  int64_t num_frames = 0;
  int64_t num_channels = 0;
  std::vector<double> values;    // [num_frames, num_channels] row-major, as in the file

  /// Index of joint `name`, -1 when absent.
  int index(const std::string& name) const;
  double fps() const { return frame_time > 0 ? 1.0 / frame_time : 0.0; }
};

/// Parses BVH text; `what` names the source in errors (line numbers are given).
BvhMotion parse_bvh(const std::string& text, const std::string& what);
/// Reads and parses a .bvh file.
BvhMotion read_bvh(const std::string& path);

/// BVH text of `m` (joints nested by parent in file order, which must be depth-first: every joint follows its
/// parent and its parent's earlier children's subtrees; values with 6 decimals). Throws Error for an order that
/// cannot be nested or values of the wrong count.
std::string format_bvh(const BvhMotion& m);
/// Writes format_bvh(m) atomically, a block of frames at a time (the whole text is never held).
void write_bvh(const std::string& path, const BvhMotion& m);

struct BvhPose {
  at::Tensor local_rotations;   // [F, N, 3, 3] float64 parent_from_joint (root: world_from_root)
  at::Tensor global_rotations;  // [F, N, 3, 3] float64 world_from_joint
  at::Tensor positions;         // [F, N, 3]    float64 world joint positions (file units)
};

/// Forward kinematics of every frame (or frames [first, first + count), count < 0 = to the end).
BvhPose bvh_forward(const BvhMotion& m, int64_t first = 0, int64_t count = -1);

/// Rest-pose (all rotations zero, no position channels) world positions [N, 3] float64 of the joints, and of
/// the end sites [N, 3] (a joint without an end site repeats its own position).
at::Tensor bvh_rest_positions(const BvhMotion& m);
at::Tensor bvh_rest_end_positions(const BvhMotion& m);

}  // namespace skelformer
