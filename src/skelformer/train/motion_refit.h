// One pose convention for every training source (`skelformer data refit`): a clip's motion is re-expressed in
// the convention of a network trained on SMPL fits, keeping where its keypoints are.
//
// Joint positions do not decide every rotation: the twist of a limb about its own axis while it is straight, how a
// bend is shared between collar and shoulder or over the three spine joints. Retargeting a BVH skeleton by
// minimal rotation decides these one way; SMPL fits (MoSh for AMASS, video fitting for AIST++) another, and a
// network trained on both learns neither. The refit puts the clip on the body (mean shape), takes its clean
// keypoints (every keypoint visible, no noise), and solves them with `solver` (IkSolver: the network with the
// mirror test, the root and pose fits): where the keypoints observe the pose the answer follows them (within
// the fits' residual), where they do not it follows the network, i.e. the SMPL fits it learned from.
// Finger rotations are kept as they are (a clip without finger motion stays without).
#pragma once

#include <ATen/Tensor.h>

#include "skelformer/ik/solver.h"
#include "skelformer/train/pose_data.h"

namespace skelformer {

struct RefitOptions {
  int pose_iterations = 4;  // Levenberg-Marquardt steps of the pose refinement (solver.h)
  double pose_prior = 0;    // 0: adaptive (clean keypoints: the noise floor)
  bool mirror_test = true;  // the network with the mirror test (solve's default)
};

struct RefitResult {
  at::Tensor rotations;       // [F, 52, 3, 3] float32 local rotations in the solver's convention
  at::Tensor trans;           // [F, 3] float32 metres
  at::Tensor betas;           // [S] float32: the clip's shape as the solver fitted it (the clip's is 0)
  at::Tensor keypoint_error;  // [F] float32 metres: mean distance of the refit's keypoints from the clip's
  at::Tensor joint_change;    // [F, 52] float32 radians: geodesic distance between the clip's and the refit's
                              // local rotations
};

/// `clip` (read_pose_clip) -> the same motion in `solver`'s convention (see above). The clip's keypoints come
/// from the solver's body at its mean shape (betas 0) in the weights' layout.
RefitResult refit_clip(const IkSolver& solver, const PoseClip& clip, const RefitOptions& options = {});

}  // namespace skelformer
