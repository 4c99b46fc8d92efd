// Triangulation of a whole capture: cameras + multi-view multi-person 2D keypoints -> 3D keypoints per person,
// with per-camera statistics for the summary.
//
// Steps, per frame:
//   1. (optional) undistort every observation to the ideal pinhole pixel of its camera (same K);
//   2. person selection (person_selection.h): for each person to output, one detection slot per view (or none);
//   3. per keypoint, PointTriangulator (dlt.h) on the selected slots: weighted DLT + view rejection.
// Cameras are matched to the 2D views by name (see match_cameras).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "skelformer/camera/camera.h"
#include "skelformer/keypoints/keypoints2d.h"
#include "skelformer/keypoints/keypoints3d.h"
#include "skelformer/triangulation/dlt.h"
#include "skelformer/triangulation/person_selection.h"

namespace skelformer {

/// For each camera in `cameras`, the index of its view in `view_names`. Matches exact names first, then names
/// reduced to their last number ("cam01_json" ~ "cam_01" ~ "1"), then, when the counts agree and nothing else
/// matched, the order (with a warning). Throws Error listing both name lists when the cameras cannot be matched
/// one-to-one.
std::vector<int> match_cameras(const std::vector<std::string>& camera_names, const std::vector<std::string>& view_names);

struct CameraStats {
  std::string name;
  int64_t usable = 0;   // observations with score >= threshold (for the selected persons)
  int64_t used = 0;     // of them, used in a valid 3D point
  int64_t dropped = 0;  // usable but rejected by the view selection (or in a rejected point)
  // Reprojection error of the valid points in this view: the mean, and the 95th percentile to within 0.03 %
  // (counted in bins, so the memory does not grow with the number of points).
  double mean_error_px = 0, p95_error_px = 0;
};

struct TriangulationSummary {
  int64_t frames = 0, persons = 0, keypoints = 0;
  int64_t points = 0, points_valid = 0;  // frames x persons x keypoints, and how many were triangulated
  double mean_error_px = 0;              // over valid points (mean over views used)
  std::vector<CameraStats> cameras;
  double seconds = 0;                    // wall time of the triangulation (without reading files)
  double keypoints_per_second = 0;
};

struct TriangulationResult {
  std::vector<Keypoints3D> persons;              // one per output person (tracked identity), each [F, K]
  std::vector<std::vector<int32_t>> selection;   // [person][C * F], camera-major: the 2D slot used per view and
                                                 // frame, -1 none
  TriangulationSummary summary;
};

/// `cameras` in calibration order; the result's views_used bits refer to that order. Shows a Progress bar
/// ("triangulate", frames) when `progress` is true. One pass over the frames: each frame's persons are selected,
/// tracked and triangulated before the next frame is looked at.
TriangulationResult triangulate_sequence(const std::vector<Camera>& cameras, const MultiViewKeypoints2D& keypoints,
                                         const TriangulationOptions& options,
                                         const PersonSelectionOptions& selection = {}, bool progress = false);
/// The same from 2D keypoints read `block_frames` frames at a time (a long capture streamed from its file, see
/// io/keypoints2d_io.h open_keypoints2d): memory holds one block of the input, whatever its length, besides the
/// outputs. The result is the same as from the whole input in memory. Calls keypoints.finish() at the end, so a
/// source's late error (a CRC) is thrown before any result is returned.
TriangulationResult triangulate_sequence(const std::vector<Camera>& cameras, Keypoints2DBlocks& keypoints,
                                         const TriangulationOptions& options, const PersonSelectionOptions& selection,
                                         bool progress, int64_t block_frames = 256);

/// Multi-line human-readable summary (frames, % triangulated, per camera mean / p95 error and views dropped).
std::string format_summary(const TriangulationSummary& s);

}  // namespace skelformer
