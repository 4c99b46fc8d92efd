#include "skelformer/pipeline/temporal_filter.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <random>

#include "skelformer/core/check.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::vector<double> sine(int64_t n, double fs, double hz, double amplitude, double phase = 0) {
  std::vector<double> x(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) x[i] = amplitude * std::sin(2 * kPi * hz * i / fs + phase);
  return x;
}

double rms(const std::vector<double>& a, const std::vector<double>& b, int64_t from, int64_t to) {
  double s = 0;
  for (int64_t i = from; i < to; ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(s / static_cast<double>(to - from));
}

TEST(Butterworth, MatchesScipyDesign) {
  // scipy.signal.butter(2, 6 / 30): b = [0.06745527, 0.13491055, 0.06745527], a = [1, -1.14298050, 0.41280160]
  const LowpassFilter f = butterworth_lowpass(2, 6.0, 60.0);
  ASSERT_EQ(f.sections.size(), 1u);
  EXPECT_NEAR(f.sections[0].b0, 0.0674552739, 1e-9);
  EXPECT_NEAR(f.sections[0].b1, 0.1349105478, 1e-9);
  EXPECT_NEAR(f.sections[0].b2, 0.0674552739, 1e-9);
  EXPECT_NEAR(f.sections[0].a1, -1.1429805025, 1e-9);
  EXPECT_NEAR(f.sections[0].a2, 0.4128015981, 1e-9);
  for (int order : {1, 2, 3, 4, 5}) {
    const LowpassFilter g = butterworth_lowpass(order, 8.0, 100.0);
    EXPECT_NEAR(lowpass_gain(g, 0.0), 1.0, 1e-12) << order;
    EXPECT_NEAR(lowpass_gain(g, 8.0), std::sqrt(0.5), 1e-9) << order;  // -3 dB at the cutoff (one pass)
    EXPECT_LT(lowpass_gain(g, 30.0), lowpass_gain(g, 15.0)) << order;
  }
  EXPECT_THROW(butterworth_lowpass(2, 30.0, 60.0), Error);
  EXPECT_THROW(butterworth_lowpass(2, 0.0, 60.0), Error);
}

TEST(Butterworth, SineInThePassbandKeepsItsAmplitudeAndPhase) {
  const double fs = 60;
  const LowpassFilter f = butterworth_lowpass(2, 6.0, fs);
  const auto x = sine(600, fs, 1.0, 0.2, 0.3);
  const auto y = filtfilt(f, x);
  // |H(1 Hz)|^2 = 0.9992: no lag (zero phase) and the amplitude within 0.2 %, also near the ends.
  EXPECT_LT(rms(x, y, 0, 600), 0.002 * 0.2);
  EXPECT_LT(rms(x, y, 30, 570), 0.001 * 0.2);
}

TEST(Butterworth, RemovesHighFrequencyNoise) {
  const double fs = 60;
  const LowpassFilter f = butterworth_lowpass(2, 6.0, fs);
  const auto clean = sine(600, fs, 1.0, 0.2);
  const auto hf = sine(600, fs, 20.0, 0.05);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<double> x(600);
  for (int i = 0; i < 600; ++i) x[i] = clean[i] + hf[i] + noise(rng);
  const auto y = filtfilt(f, x);
  const double before = rms(x, clean, 30, 570), after = rms(y, clean, 30, 570);
  EXPECT_GT(before, 0.035);
  EXPECT_LT(after, 0.15 * before);  // the 20 Hz tone is down by |H|^2 = 1/800, white noise by ~4.5x in amplitude
  // The 20 Hz tone alone: gone.
  const auto y_hf = filtfilt(f, hf);
  double peak = 0;
  for (int i = 30; i < 570; ++i) peak = std::max(peak, std::abs(y_hf[i]));
  EXPECT_LT(peak, 0.002 * 0.05 * 2);
}

TEST(Butterworth, ConstantAndShortRunsAreUnchanged) {
  const LowpassFilter f = butterworth_lowpass(2, 6.0, 60.0);
  std::vector<double> c(40, 1.75);
  for (double v : filtfilt(f, c)) EXPECT_NEAR(v, 1.75, 1e-12);
  std::vector<double> one{3.0};
  EXPECT_EQ(filtfilt(f, one), one);
  EXPECT_EQ(filtfilt_padding(f), 9);
  const std::vector<double> short_run{1.0, 2.5, 2.0, 4.0, 3.0, 1.0, 0.0, 2.0, 1.0};  // 9 samples: too short
  EXPECT_EQ(filtfilt(f, short_run), short_run);
  std::vector<double> ramp(10);  // 10 samples: filtered; a line stays (nearly) a line
  for (int i = 0; i < 10; ++i) ramp[i] = 0.01 * i;
  const auto y = filtfilt(f, ramp);
  for (int i = 0; i < 10; ++i) EXPECT_NEAR(y[i], ramp[i], 2e-4) << i;
}

TEST(KeypointFilter, FiltersPresentRunsAndKeepsMissingFrames) {
  Keypoints3D k;
  k.layout = "coco17";
  k.fps = 60;
  k.frames = 120;
  k.num_keypoints = 2;
  k.keypoints.assign(120 * 2 * 3, 0.f);
  k.confidence.assign(120 * 2, 1.f);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.005);
  for (int t = 0; t < 120; ++t)
    for (int j = 0; j < 2; ++j)
      for (int d = 0; d < 3; ++d)
        k.keypoints[(t * 2 + j) * 3 + d] = static_cast<float>(0.5 * j + 0.1 * d + 0.1 * std::sin(t / 20.0) + noise(rng));
  for (int t = 50; t < 60; ++t) {  // keypoint 1 missing for 10 frames
    k.confidence[t * 2 + 1] = 0;
    for (int d = 0; d < 3; ++d) k.keypoints[(t * 2 + 1) * 3 + d] = NAN;
  }
  const Keypoints3D f = filter_keypoints3d(k, TemporalFilterOptions{});
  for (int t = 50; t < 60; ++t) {
    EXPECT_TRUE(std::isnan(f.keypoints[(t * 2 + 1) * 3]));
    EXPECT_EQ(f.confidence[t * 2 + 1], 0.f);
  }
  double jitter_in = 0, jitter_out = 0;
  for (int t = 1; t + 1 < 120; ++t) {
    auto acc = [&](const Keypoints3D& s) {
      const float* a = &s.keypoints[((t - 1) * 2) * 3];
      const float* b = &s.keypoints[(t * 2) * 3];
      const float* c = &s.keypoints[((t + 1) * 2) * 3];
      return std::abs(a[0] - 2 * b[0] + c[0]);
    };
    jitter_in += acc(k);
    jitter_out += acc(f);
  }
  EXPECT_LT(jitter_out, 0.1 * jitter_in);
  for (size_t i = 0; i < f.keypoints.size(); ++i)
    if (std::isfinite(k.keypoints[i])) {
      EXPECT_NEAR(f.keypoints[i], k.keypoints[i], 0.03);
    }
  Keypoints3D no_rate = k;
  no_rate.fps = 0;
  EXPECT_THROW(filter_keypoints3d(no_rate, TemporalFilterOptions{}), Error);
}

// A rotation about a tilted axis whose angle runs from 2 to 4.5 rad: through pi, where the axis-angle vector
// (angle kept in [0, pi]) jumps to the opposite axis and the quaternion (w >= 0) changes sign. Filtered, it must
// stay on the input's path, without a flip.
TEST(PoseFilter, RotationThroughTheSignBoundaryDoesNotFlip) {
  const int64_t F = 200;
  const double fs = 60;
  auto axis = torch::tensor({0.3, 0.4, std::sqrt(1 - 0.25)}, torch::kDouble);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.01);
  at::Tensor aa = torch::zeros({F, 2, 3}, torch::kDouble);
  for (int64_t t = 0; t < F; ++t) {
    const double angle = 2.0 + 2.5 * static_cast<double>(t) / (F - 1);
    aa[t][0] = axis * angle + torch::tensor({noise(rng), noise(rng), noise(rng)}, torch::kDouble);
    aa[t][1] = torch::tensor({0.1, 0.0, 0.2 * std::sin(t / 10.0)}, torch::kDouble);
  }
  const at::Tensor R_in = axis_angle_to_matrix(aa);
  const at::Tensor poses = matrix_to_axis_angle(R_in).reshape({F, 6});  // the representation with the jump
  const at::Tensor step_in = geodesic_distance(R_in.slice(0, 1, F), R_in.slice(0, 0, F - 1));
  // The input's axis-angle vector does flip (the representation's jump is in the test data).
  EXPECT_GT((poses.slice(0, 1, F) - poses.slice(0, 0, F - 1)).norm(2, -1).max().item<double>(), 3.0);

  const at::Tensor out = filter_axis_angle_poses(poses, fs, TemporalFilterOptions{});
  ASSERT_EQ(out.sizes(), poses.sizes());
  const at::Tensor R_out = axis_angle_to_matrix(out.reshape({F, 2, 3}));
  const at::Tensor step_out = geodesic_distance(R_out.slice(0, 1, F), R_out.slice(0, 0, F - 1));
  EXPECT_LT(step_out.max().item<double>(), 0.05);  // the ramp's step is 0.0126 rad; a flip would be ~pi
  EXPECT_LT(step_out.select(1, 0).mean().item<double>(), step_in.select(1, 0).mean().item<double>());
  const at::Tensor dev = geodesic_distance(R_out, R_in);
  EXPECT_LT(dev.max().item<double>(), 0.04);  // stays on the input's path (noise 0.017 rad)
  // Unit quaternions after renormalisation: matrices are rotations.
  const at::Tensor eye = torch::eye(3, torch::kDouble);
  EXPECT_LT((R_out.matmul(R_out.transpose(-1, -2)) - eye).abs().max().item<double>(), 1e-9);
}

TEST(PoseFilter, QuaternionContinuity) {
  at::Tensor q = torch::tensor({{1.0, 0.0, 0.0, 0.0}, {-0.99, -0.1, 0.0, 0.0}, {0.98, 0.2, 0.0, 0.0}}, torch::kDouble);
  const at::Tensor c = make_quaternions_continuous(q);
  EXPECT_GT(c[1][0].item<double>(), 0);
  EXPECT_GT(c[2][0].item<double>(), 0);
  EXPECT_EQ(q[1][0].item<double>(), -0.99);  // the input is not modified
}

TEST(Jitter, MeanAccelerationOfPositions) {
  at::Tensor p = torch::zeros({6, 1, 3}, torch::kDouble);
  for (int t = 0; t < 6; ++t) p[t][0][0] = 0.5 * t * t;  // constant acceleration 1 per frame^2
  EXPECT_NEAR(mean_acceleration(p), 1.0, 1e-12);
  p[0][0][1] = NAN;  // the triple that uses frame 0 is skipped
  p[5][0][0] = 100;
  EXPECT_NEAR(mean_acceleration(p), (1.0 + 1.0 + std::abs(100 - 2 * 8 + 4.5)) / 3, 1e-9);
  p[5][0][0] = NAN;
  EXPECT_NEAR(mean_acceleration(p), 1.0, 1e-12);
}

}  // namespace
}  // namespace skelformer
