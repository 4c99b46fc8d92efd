// Retargeting BVH motion (CMU's 31-joint skeleton) onto an SMPL+H body's skeleton.
//
// Global-rotation transfer with a per-joint rest alignment:
//   1. For each SMPL+H body joint j with a source joint c(j) (table in bvh_retarget.cpp), the rest alignment A_j
//      is the rotation that takes the body's rest bone direction(s) at j (from its rest joints, betas = 0) onto
//      the BVH's rest (zero-rotation) bone direction(s) at c(j): the minimal rotation for one bone, a weighted
//      Kabsch fit when a second direction (e.g. the pelvis' left-right axis, the palm's up axis) fixes the twist.
//      This absorbs the rest-pose difference (CMU's zero pose is not SMPL's T-pose with SMPL's local frames).
//   2. Per frame, world rotations transfer as R_smpl_global(j) = R_bvh_global(c(j)) * A_j, so the limb twist comes
//      from the source rotations, not from joint positions.
//   3. Local rotations follow: R_local(j) = R_global(parent(j))^T R_global(j).
// Fingers are not in CMU: hand joints 22..51 are left at rest (identity); training adds synthetic hand poses.
// Translation: trans = scale * p_bvh(root) - J_rest(0), so the pelvis follows the BVH root.
#pragma once

#include <ATen/Tensor.h>

#include <string>

#include "skelformer/body/body_model.h"
#include "skelformer/io/bvh_io.h"

namespace skelformer {

/// CMU ASF length units -> metres: (1 / 0.45) * 2.54 / 100 (CMU mocap FAQ).
constexpr double kCmuUnitsToMetres = (1.0 / 0.45) * 2.54 / 100.0;

struct RetargetOptions {
  double scale = 0.0;   // file units -> metres; 0 = automatic (CMU skeleton: kCmuUnitsToMetres; else an Error)
  int64_t first = 0;    // first frame (CMU's converted files: frame 0 is an added T-pose; skip with first = 1)
  int64_t step = 1;     // keep every step-th frame (e.g. 4: 120 Hz -> 30 Hz)
};

struct RetargetedMotion {
  at::Tensor rotations;  // [F, 52, 3, 3] float64 local rotations (SMPL+H, parent_from_joint)
  at::Tensor trans;      // [F, 3] float64 metres
  double fps = 0.0;      // after subsampling
};

/// True when the BVH has every CMU joint the retargeting needs.
bool is_cmu_skeleton(const BvhMotion& bvh);

/// Retargets `bvh` onto `body` (an SMPL+H-layout model with 52 joints). `what` names the source in errors.
RetargetedMotion retarget_bvh(const BvhMotion& bvh, const BodyModel& body, const RetargetOptions& options,
                              const std::string& what);

}  // namespace skelformer
