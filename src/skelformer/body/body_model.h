// BodyModel: the immutable arrays of an SMPL-family body (SMPL, SMPL+H, SMPL-X, or the project's open
// default body, which uses the SMPL+H layout). Per-pose state lives elsewhere (BodyParams / BodyOutput in
// body.h). All tensors are float32 on `device()` unless stated; units are metres; frame is SMPL's
// (y up, facing +z, subject's left on +x).
#pragma once

#include <ATen/Tensor.h>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace skelformer {

enum class BodyFamily { kSMPL, kSMPLH, kSMPLX };

/// "smpl", "smplh", "smplx".
std::string family_name(BodyFamily f);
/// Joint count of a family: 24, 52, 55.
int64_t family_num_joints(BodyFamily f);

/// A sparse-in-practice vertex -> keypoint regressor for one keypoint layout.
struct KeypointRegressor {
  at::Tensor matrix;               // [K, V] float32, rows sum to 1
  std::vector<std::string> names;  // [K], the layout's keypoint names
};

struct BodyModel {
  std::string name;               // "default", or the file's stem
  std::string gender = "neutral"; // "male" | "female" | "neutral"
  BodyFamily family = BodyFamily::kSMPLH;

  at::Tensor v_template;   // [V, 3]        rest vertices for betas = 0
  at::Tensor shapedirs;    // [V, 3, S]     linear shape basis (betas standard-normal)
  at::Tensor posedirs;     // [V, 3, 9(J-1)] pose corrective basis, SMPL layout (rows of R_j - I, joints 1..J-1)
  at::Tensor J_regressor;  // [J, V]        rest joints = J_regressor @ (v_template + shapedirs . betas)
  at::Tensor weights;      // [V, J]        LBS weights, rows sum to 1
  at::Tensor faces;        // [F, 3] int64  triangle vertex indices, counter-clockwise seen from outside
  std::vector<int64_t> parents;  // [J], parents[0] = -1, parents[j] < j

  /// Keyed by layout name ("wholebody65", "h36m17"); stored in npz as kpreg_<layout> / kpnames_<layout>.
  std::map<std::string, KeypointRegressor> keypoint_regressors;

  int64_t num_vertices() const;
  int64_t num_joints() const;
  int64_t num_betas() const;   // S
  int64_t num_faces() const;

  /// Throws Error naming `what` (e.g. the file) and the misshaped array when the arrays are inconsistent:
  /// wrong ranks, V/J/S mismatches, parents out of order, faces out of range, NaN.
  void validate(const std::string& what) const;

  /// True when posedirs has a non-zero entry (the default body has none). Two reductions over posedirs
  /// without a temporary the size of posedirs.
  bool has_pose_correctives() const;

  /// A copy with every tensor on `device` (e.g. at::kCUDA).
  BodyModel to(at::Device device) const;
  at::Device device() const;
};

}  // namespace skelformer
