// Accuracy of a trained solver on held-out mocap under the paper's ablation protocol (Sec. 4.4, Tab. 3):
// ground-truth poses from whole held-out clips (clips without finger capture, such as CMU's: random natural hands
// by default, or the hands as the clip has them with `recorded_hands`), one random shape per clip
// (betas ~ N(0, I)), the clip's translation; keypoints from the body's own forward() and keypoint regressor;
// each keypoint occluded with probability `occlusion` and Gaussian noise of `noise_m` added; then the full
// `solve` path (mirror test, sequence betas, translation recovery).
// Metrics (geometry/metrics.h; world frame, no alignment): MPJPE over the 52 joints, MPVPE over every vertex
// (and PA-MPVPE after a per-frame similarity alignment), mean geodesic error of
// the 52 local rotations (and of the 22 body joints alone; per joint next to the error of a constant mean-pose
// answer). Breakdown of the MPVPE: the predicted rotations with the true shape and translation (pose only), the
// predicted shape with the true rotations and translation (shape only), and the mean distance of the recovered
// root translation from the true one. `hide_part` (keypoints/layout.h's body_part_names(), e.g. "hands") makes
// that part missing in every frame, as in a BODY_25-type input; the body MPVPE, over the vertices whose largest
// skinning weight is on a body joint (0-21, so without the fingers), compares such input with the full layout.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "skelformer/ik/solver.h"
#include "skelformer/train/pose_data.h"

namespace skelformer {

struct EvalOptions {
  double occlusion = 0.2;
  double noise_m = 0.02;
  SolveOptions solve;               // mirror test, root and shape fits (vertices are always on)
  int64_t max_frames_per_clip = 0;  // > 0: evenly subsample longer clips
  uint64_t seed = 1;
  // Clips without finger capture (PoseClip::has_hands false): false draws random natural hands per frame
  // (random_hand_poses), true keeps the clip's own hands (the rest pose for retargeted BVH), as an AMASS
  // evaluation keeps the constant hands of its captures without finger markers.
  bool recorded_hands = false;
  std::string hide_part;  // "" or a body part missing in every frame (e.g. "hands")
};

struct EvalMetrics {
  double mpjpe_mm = 0, mpvpe_mm = 0, rotation_error_deg = 0, body_rotation_error_deg = 0;
  double mpvpe_body_mm = 0;  // MPVPE over the body vertices (largest skinning weight on joints 0-21)
  double pa_mpvpe_mm = 0;    // MPVPE after each frame's similarity alignment (geometry/metrics.h)
  double mpvpe_pose_only_mm = 0, mpvpe_shape_only_mm = 0, trans_error_mm = 0;  // breakdown (see above)
  double noise_estimate_mm = -1;  // mean over clips of solve's keypoint noise estimate (-1: not estimated)
  // MPVPE over the body vertices of each region (largest skinning weight on its joints): "torso" (pelvis, spine,
  // collars), "head" (neck, head), "arms" (shoulders, elbows), "hands" (wrists: the palms), "legs" (hips to toes).
  std::vector<std::pair<std::string, double>> region_mpvpe_mm;
  std::vector<double> joint_rotation_error_deg;  // [J] mean geodesic error per joint
  // [J] the same for a constant answer, the network's mean pose Theta_m (root: the identity): how much each
  // joint moves in the clips, the error a joint that the keypoints tell nothing about would have.
  std::vector<double> mean_pose_joint_rotation_error_deg;
  int64_t frames = 0, clips = 0;
};

EvalMetrics evaluate_solver(const IkSolver& solver, const std::vector<PoseClip>& clips, const EvalOptions& options);

}  // namespace skelformer
