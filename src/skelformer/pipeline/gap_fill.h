// Frames without a usable solve (no person triangulated, too few keypoints, a fit far from the keypoints) in a
// captured motion: which they are, and what replaces them.
//
// Policy (docs/capture.md):
//   - a run of invalid frames between two valid frames that lasts at most `max_fill_seconds` (its frame count
//     / fps) is filled: every joint's rotation by spherical linear interpolation (slerp) of the two valid
//     frames' quaternions (the shorter arc), the translation linearly;
//   - a longer run, or one at the start or end of the sequence, holds a pose: the last valid frame before it
//     (at the start: the first valid frame after it).
// A sequence with no valid frame cannot be filled (Error).
#pragma once

#include <ATen/Tensor.h>

#include <cstdint>
#include <string>
#include <vector>

namespace skelformer {

/// Why a frame is not solved from data (0 = it is).
enum class FrameIssue : int8_t { kNone = 0, kNoPerson = 1, kFewKeypoints = 2, kPoorFit = 3 };

/// "no person", "too few keypoints", "poor fit" ("" for kNone).
std::string frame_issue_name(FrameIssue issue);

struct GapPolicy {
  double max_fill_seconds = 0.5;  // longer runs are held, not interpolated
};

/// One run of invalid frames, [begin, end).
struct FrameGap {
  int64_t begin = 0, end = 0;
  bool filled = false;  // true: interpolated; false: held
  int64_t hold_frame = -1;  // the valid frame whose pose a held run repeats (-1 when filled)
  std::vector<std::pair<FrameIssue, int64_t>> issues;  // frames per issue in the run, most frequent first

  int64_t frames() const { return end - begin; }
  /// "frames 12-20 (9, 0.15 s): filled; no person 9"  (frame numbers inclusive, from 0).
  std::string describe(double fps) const;
};

/// The runs of frames whose issue is not kNone, classified by `policy` at `fps` (> 0). `issues` [F].
std::vector<FrameGap> find_gaps(const std::vector<FrameIssue>& issues, double fps, const GapPolicy& policy);

/// Replaces the gaps' frames of poses [F, 3J] (axis-angle, float64) and trans [F, 3] (float64) in place, as
/// described above. Throws Error when every frame is invalid.
void fill_gaps(at::Tensor& poses, at::Tensor& trans, const std::vector<FrameGap>& gaps);

/// Spherical linear interpolation of unit quaternions (w, x, y, z) along the shorter arc, u in [0, 1].
void slerp(const double* q0, const double* q1, double u, double* out);

}  // namespace skelformer
