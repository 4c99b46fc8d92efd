// What a capture reports: printed (format_capture_summary) and written as summary.json (capture_summary_json).
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "skelformer/pipeline/capture_scene.h"
#include "skelformer/pipeline/gap_fill.h"

namespace skelformer {

struct CaptureStageTiming {
  std::string stage;        // detect | triangulate | solve | export | overlay (only with the overlay)
  bool ran = false;         // false: its outputs were read from the folder (--from)
  double seconds = 0;       // wall time of the stage, file reading and writing included
  bool per_camera = false;  // its cost grows with the number of cameras (detect, triangulate)
};

struct CaptureSummary {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::string input;        // "videos" | "keypoints2d (body25b)" | "out_dir (--from ...)"
  std::string layout;       // layout of the 2D / 3D keypoints
  int64_t frames = 0, cameras = 0;
  double fps = 0;
  std::vector<CaptureStageTiming> stages;

  // Triangulation (from keypoints3d.npz)
  int64_t points = 0, points_triangulated = 0;  // frames x keypoints, and how many are present
  double reprojection_median_px = kNaN, reprojection_p95_px = kNaN;

  // Filtering
  bool filtered = false;
  std::string filter;       // "Butterworth, zero-phase, order 2 x 2 passes, 6 Hz on the 3D keypoints" or "off"

  // Solve
  double keypoint_error_median_mm = kNaN, keypoint_error_p95_mm = kNaN;  // over the frames solved from data
  int64_t frames_valid = 0, frames_filled = 0, frames_held = 0;
  std::vector<FrameGap> gaps;

  CaptureScene scene;
  std::vector<std::pair<std::string, std::string>> outputs;  // (what, path)

  /// ms per frame of a stage, and normalised to 4 cameras for the per-camera stages (detect, triangulate).
  double ms_per_frame(const CaptureStageTiming& s) const;
  double ms_per_4_camera_frame(const CaptureStageTiming& s) const;
};

/// Multi-line text for the terminal.
std::string format_capture_summary(const CaptureSummary& s);
/// summary.json's text (see docs/capture.md for the members).
std::string capture_summary_json(const CaptureSummary& s);

}  // namespace skelformer
