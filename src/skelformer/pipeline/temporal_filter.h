// Temporal low-pass filtering of a capture: zero-phase Butterworth (forward-backward, as scipy's sosfiltfilt and
// Pose2Sim's filter do) on 3D keypoints before the IK solve and, on request, on the solved poses afterwards.
//
// Design: a Butterworth low-pass of order `order` by the bilinear transform with pre-warping, as second-order
// sections (one first-order section when the order is odd), each normalised to unity gain at 0 Hz. filtfilt
// runs it forwards and backwards, so the phase is zero and the magnitude response is squared: `order` 2 is
// Pose2Sim's "order 4" (butter(order / 2) then filtfilt), -6 dB at the cutoff. The ends are padded by odd
// reflection (2 x[0] - x[i]) of 3 (2 sections + 1) samples (9 for order 2; one fewer tap for an odd order) and
// every section starts in its steady state for the first padded sample (scipy's sosfiltfilt with its default
// padding), so a constant passes unchanged. A signal no longer than the padding is left as it is (scipy refuses
// it): too short to filter without end effects.
//
// Missing data is never invented: the keypoint filter runs on each maximal run of frames where the keypoint is
// present (confidence > 0 and finite) and leaves the missing frames missing; runs no longer than the padding
// (0.15 s at 60 fps for order 2) stay unfiltered.
//
// Rotations are filtered as unit quaternions: each joint's sequence is first made continuous (q and -q are the
// same rotation: a quaternion whose dot product with its predecessor is negative is negated), then each
// component is filtered and the result renormalised, so a sequence that crosses the sign boundary (a rotation
// angle through pi) is smoothed without a flip.
#pragma once

#include <ATen/Tensor.h>

#include <cstdint>
#include <string>
#include <vector>

#include "skelformer/keypoints/keypoints3d.h"

namespace skelformer {

/// One second-order section, transposed direct form II: y = b0 x + z1; z1 = b1 x - a1 y + z2; z2 = b2 x - a2 y.
struct Biquad {
  double b0 = 1, b1 = 0, b2 = 0, a1 = 0, a2 = 0;
};

struct LowpassFilter {
  std::vector<Biquad> sections;
  double cutoff_hz = 0, sample_rate_hz = 0;
  int order = 0;
};

/// Butterworth low-pass of `order` (1..8) with -3 dB (one pass) at `cutoff_hz` for `sample_rate_hz`. Throws
/// Error unless 0 < cutoff_hz < sample_rate_hz / 2.
LowpassFilter butterworth_lowpass(int order, double cutoff_hz, double sample_rate_hz);

/// |H(f)| of one pass (filtfilt applies it twice: |H|^2).
double lowpass_gain(const LowpassFilter& f, double frequency_hz);

/// Samples of odd-reflection padding at each end; signals of at most this many samples are not filtered.
int64_t filtfilt_padding(const LowpassFilter& f);

/// Zero-phase filtering of n samples `stride` doubles apart, in place (see above).
void filtfilt(const LowpassFilter& f, double* x, int64_t n, int64_t stride = 1);
std::vector<double> filtfilt(const LowpassFilter& f, const std::vector<double>& x);

struct TemporalFilterOptions {
  int order = 2;             // per pass; filtfilt doubles it (Pose2Sim's "order 4")
  double cutoff_hz = 6.0;    // see docs/capture.md for how the default was chosen
};

/// Filters every keypoint coordinate of `k` over time (runs of present frames, see above); confidence,
/// diagnostics and missing points are unchanged. Needs k.fps > 0 and cutoff < fps / 2 (else Error).
Keypoints3D filter_keypoints3d(const Keypoints3D& k, const TemporalFilterOptions& options);

/// Makes a quaternion sequence [F, ..., 4] (w, x, y, z) sign-continuous along dim 0 (in place on a copy).
at::Tensor make_quaternions_continuous(const at::Tensor& q);

/// Filters axis-angle poses [F, 3J] (float64) joint by joint as quaternions (see above) and returns [F, 3J].
at::Tensor filter_axis_angle_poses(const at::Tensor& poses, double fps, const TemporalFilterOptions& options);

/// Filters every column of a [F, D] signal (float64), e.g. the root translation.
at::Tensor filter_columns(const at::Tensor& x, double fps, const TemporalFilterOptions& options);

/// Mean over frames and joints of |p[t+1] - 2 p[t] + p[t-1]| (metres per frame^2) of positions [F, J, 3],
/// over triples where all three are finite: the jitter measure of docs/capture.md. NaN when there is none.
double mean_acceleration(const at::Tensor& positions);

}  // namespace skelformer
