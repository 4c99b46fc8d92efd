// The capture measured end to end against a known truth (`skelformer bench studio`): a motion rendered by a
// synthetic studio (synth/studio_writer.h: a ring of calibrated cameras, person colours, floor, backdrop) is
// captured from its images by run_capture, as a user runs it (detector, triangulation, filter, solve, gap
// filling), and the captured motion is compared with the rendered one.
//
// What it tells apart:
//   detection_error_mm     the triangulated detections against the truth body's keypoints of the same layout
//                          (the body's regressor): the detector's own meaning of "shoulder" or "hip" plus its
//                          noise, i.e. what a learned regressor (paper Sec. 3.3) can and cannot remove;
//   fitted_keypoint_error  the captured body's keypoints against the truth's, both through the same regressor;
//   MPVPE / MPJPE          the captured mesh and joints against the truth's (frames solved from data).
// The truth and the capture share the body model, so the errors are the pipeline's, not a model mismatch; the
// rendered person is not a real one, so the detector's errors here are a lower bound for real footage.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "skelformer/body/body_model.h"
#include "skelformer/io/motion_io.h"
#include "skelformer/pipeline/capture.h"
#include "skelformer/synth/studio_writer.h"

namespace skelformer {

struct StudioBenchmarkOptions {
  StudioOptions studio;      // the rig (cameras, resolution, distance, ...) and the person's colours
  CaptureOptions capture;    // detector, solve, weights, body, ...; calibration, videos, fps and out_dir are set
                             // per clip
  std::string work_dir;      // <work_dir>/<name>/studio and <work_dir>/<name>/capture (must not exist)
  bool keep_images = false;  // false: the rendered image folders are removed once the clip is captured
};

struct StudioBenchmarkResult {
  std::string name;
  int64_t frames = 0, valid_frames = 0;  // valid: solved from data (motion.npz `valid`)
  double triangulated_share = 0;         // of the frames x keypoints slots
  // Over the valid frames (mm):
  double mpvpe_mm = 0, mpvpe_body_mm = 0, pa_mpvpe_mm = 0, mpjpe_body_mm = 0;
  double mpvpe_all_frames_mm = 0;  // every frame, filled and held ones included
  std::vector<std::string> keypoint_names;       // [K] of the capture's layout
  std::vector<double> detection_error_mm;        // [K] median over frames where triangulated (NaN: never)
  std::vector<double> detection_offset_mm;       // [K] length of the per-axis median of (detection - truth):
                                                 // the part a regressor can absorb
  std::vector<double> fitted_keypoint_error_mm;  // [K] median over the valid frames
  double render_seconds = 0, capture_seconds = 0;
};

/// Renders `motion` (poses [F, 156] float64 of `body`, trans [F, 3], betas [S] or none) into
/// <work_dir>/<name>/studio, captures it into <work_dir>/<name>/capture with options.capture and compares the
/// result with the motion. `body` must be the body that options.capture.body names (its regressor of the
/// capture's layout defines the truth keypoints). Throws Error when the work folders exist, the capture fails or
/// the capture's frame count differs from the motion's.
StudioBenchmarkResult run_studio_benchmark(const BodyModel& body, const MotionSequence& motion,
                                           const std::string& name, const StudioBenchmarkOptions& options);

/// The mean of each figure over `results` (keypoint lists: the mean of the finite per-clip values), named "mean".
StudioBenchmarkResult mean_studio_result(const std::vector<StudioBenchmarkResult>& results);

/// The report: a Markdown page (per clip and the mean: frames, triangulated share, MPVPE, body vertices,
/// PA-MPVPE, body MPJPE; then per keypoint of the mean: detection error, its median offset, the fitted body's
/// error)
/// and the same figures as CSV (one row per clip and keypoint, clip "mean" included).
std::string studio_benchmark_markdown(const std::vector<StudioBenchmarkResult>& clips, const std::string& title);
std::string studio_benchmark_csv(const std::vector<StudioBenchmarkResult>& clips);
/// A PNG of the mean's per-keypoint errors (x: keypoint index of the layout, as in the Markdown table).
void write_studio_benchmark_plot(const StudioBenchmarkResult& mean, const std::string& path);

}  // namespace skelformer
