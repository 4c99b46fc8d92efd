// SMPL-family motion as an animated, skinned glTF 2.0 binary (.glb) for animation tools (Blender, game engines,
// three.js / Babylon viewers). Written by hand (nlohmann-json for the JSON chunk); the tests read it back with
// tinygltf and the Khronos glTF-Validator, which reports no errors or warnings on it.
//
// Contents (one scene, one mesh, one skin, one animation; metres; the axes of the motion given, which the export
// frame (io/export_frame.h) makes +Y up):
//   nodes 0..J-1  the joints, node j = body joint j, named by the family's joint names (`pelvis` ... `right_thumb3`
//                 for SMPL+H), nested as the body's tree; rest translation J(betas)[j] - J(betas)[parent] (the root:
//                 J(betas)[0]), no rest rotation. Node J: `body`, the skinned mesh, a scene root without transform.
//   mesh          the shaped rest mesh v_template + shapedirs . betas (the bind pose, SMPL's model frame), its
//                 area-weighted vertex normals, the body's triangles (UNSIGNED_SHORT or UNSIGNED_INT indices), and
//                 the skinning weights as JOINTS_0/WEIGHTS_0 (+ JOINTS_1/WEIGHTS_1 when a vertex has more than four
//                 influences): each vertex keeps its largest `max_influences` weights, renormalised to sum 1.
//                 One plain material. Pose blend shapes (posedirs) cannot be expressed in glTF skinning, so the
//                 mesh is plain LBS: a viewer shows the body without SMPL's pose correctives (joints are exact).
//   skin          joints = nodes 0..J-1, skeleton = node 0, inverse bind matrices = translation(-J(betas)[j]).
//   animation     `motion`: per joint a rotation channel (the local rotation R_j as a unit quaternion x, y, z, w,
//                 sign-continuous over frames), plus the root's translation channel (the root joint's position);
//                 LINEAR samplers, keyframe times frame / fps seconds (one shared input).
// Animated joint world transforms are SMPL's FK: G_j = G_parent [R_j | J_j - J_parent], root [R_0 | root position].
#pragma once

#include <ATen/Tensor.h>

#include <cstdint>
#include <string>
#include <vector>

#include "skelformer/body/body_model.h"
#include "skelformer/io/motion_io.h"

namespace skelformer {

struct GltfExportOptions {
  int max_influences = 8;                   // 4 or 8 joints per vertex (one or two JOINTS/WEIGHTS sets)
  std::string generator = "SkelFormer-C++";  // asset.generator
};

/// Everything a skinned, animated glb holds (float64 or float32 tensors, any device).
struct SkinnedAnimation {
  at::Tensor rest_vertices;            // [V, 3] metres, the bind pose
  at::Tensor faces;                    // [T, 3] int64
  at::Tensor weights;                  // [V, J] skinning weights (rows sum to 1)
  at::Tensor rest_joints;              // [J, 3] metres, the bind pose's joints
  std::vector<int64_t> parents;        // [J], parents[0] = -1, parents[j] < j
  std::vector<std::string> names;      // [J] node names
  at::Tensor rotations;                // [F, J, 3, 3] local rotations (root: world_from_root), or undefined:
  at::Tensor poses;                    // [F, 3J] the same as axis-angles (used when rotations is undefined;
                                       // converted a block of frames at a time, so a long motion's rotations are
                                       // never all held)
  at::Tensor root_positions;           // [F, 3] the root joint's world position, metres
  double fps = 0.0;                    // > 0
};

/// The animation of a sequence on `body` (poses converted to the body's family, betas zero-padded), in the
/// sequence's own axes (call to_export_frame first for +Y up). The sequence's fps must be > 0.
SkinnedAnimation motion_to_skinned_animation(const MotionSequence& motion, const BodyModel& body);

/// The .glb bytes of `a`; throws Error naming the field for inconsistent input. `what` names the target in errors.
std::string format_glb(const SkinnedAnimation& a, const GltfExportOptions& options, const std::string& what = "glb");

/// Writes format_glb(a) atomically (temporary file + rename); errors name the file.
void write_glb(const std::string& path, const SkinnedAnimation& a, const GltfExportOptions& options = {});

}  // namespace skelformer
