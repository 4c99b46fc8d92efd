// `skelformer bench accuracy`: the paper's robustness protocol (Sec. 4.4, Fig. 5) for several solvers on any
// folder of AMASS-layout motion files.
//
// Each clip gives a contiguous window of frames (temporal solvers need consecutive frames) at about 30 fps, one
// random shape (betas ~ N(0, I)) and random natural hands where it has no finger capture. Per condition the
// keypoints come from the body's forward() and keypoint regressor; each is occluded with the condition's
// probability and Gaussian noise is added, with the same random draws for every solver. Conditions: a noise
// sweep (no occlusion), an occlusion sweep (no noise) and "end effectors": only the 7 keypoints of a sparse,
// VR-style setup (nose, wrists, ankles, hips), without noise.
// Metrics, per solver and condition (geometry/metrics.h, world frame unless PA): MPJPE, PA-MPJPE, PCK@150 mm
// and AUC over the 52 joints; MPVPE and PA-MPVPE over every vertex; the mean geodesic rotation error of the 52
// local rotations and of the 22 body joints; the MPJPE of the corrupted input keypoints against the clean ones
// ("input"); and the solver's wall time.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "skelformer/ik/solver.h"
#include "skelformer/train/pose_data.h"

namespace skelformer {

struct AccuracyCondition {
  std::string sweep;      // "noise", "occlusion" or "end effectors"
  double noise_m = 0;
  double occlusion = 0;
  bool end_effectors = false;
};

/// The paper's conditions: noise_mm at no occlusion, occlusion at no noise, then the end-effector condition.
std::vector<AccuracyCondition> accuracy_conditions(const std::vector<double>& noise_mm,
                                                   const std::vector<double>& occlusion, bool end_effectors);

/// One solver to benchmark: a label for the tables, the IK solver (weights) and its options (`solver` set).
struct AccuracyEntry {
  std::string label;
  const IkSolver* solver = nullptr;
  SolveOptions options;
};

struct AccuracyRow {
  std::string solver;
  AccuracyCondition condition;
  int64_t frames = 0;
  double mpjpe_mm = 0, pa_mpjpe_mm = 0, mpvpe_mm = 0, pa_mpvpe_mm = 0, pck150 = 0, auc = 0;
  double rotation_error_deg = 0, body_rotation_error_deg = 0, input_mpjpe_mm = 0, seconds = 0;
};

struct AccuracyBenchOptions {
  std::vector<AccuracyCondition> conditions;
  int64_t frames_per_clip = 100;  // the middle window of each clip (0 = the whole clip)
  uint64_t seed = 1;
};

/// The 7 keypoints of the end-effector condition, by name.
const std::vector<std::string>& end_effector_keypoints();

/// Runs every entry on every condition; rows ordered by condition, then entry. Entries must share the body and
/// the layout. Shows progress per condition and solver.
std::vector<AccuracyRow> run_accuracy_benchmark(const std::vector<AccuracyEntry>& entries,
                                                const std::vector<PoseClip>& clips, const AccuracyBenchOptions& options);

/// The rows as CSV (header + one line per row) and as Markdown (one table of every metric, then the
/// comparisons of the first entry with each other: error ratios at the hardest noise and at 20 % occlusion,
/// and the speed ratio).
std::string accuracy_csv(const std::vector<AccuracyRow>& rows);
std::string accuracy_markdown(const std::vector<AccuracyRow>& rows);

/// Fig. 5-style PNGs: MPJPE and MPVPE against the noise sigma and against the occlusion rate, one line per
/// solver (plus the input's MPJPE under noise). Writes <prefix>_mpjpe.png and <prefix>_mpvpe.png; returns
/// their paths.
std::vector<std::string> write_accuracy_plots(const std::vector<AccuracyRow>& rows, const std::string& prefix);

}  // namespace skelformer
