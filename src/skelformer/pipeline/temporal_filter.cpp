#include "skelformer/pipeline/temporal_filter.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <complex>

#include "skelformer/core/check.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {

LowpassFilter butterworth_lowpass(int order, double cutoff_hz, double fs) {
  SF_THROW_IF(order < 1 || order > 8, "Butterworth filter: order {} (expected 1..8)", order);
  SF_THROW_IF(!(fs > 0), "Butterworth filter: sample rate {} Hz (expected > 0)", fs);
  SF_THROW_IF(!(cutoff_hz > 0 && cutoff_hz < fs / 2), "Butterworth filter: cutoff {} Hz at {} frames/s (expected "
              "0 < cutoff < {} Hz, half the frame rate)", cutoff_hz, fs, fs / 2);
  LowpassFilter f;
  f.order = order;
  f.cutoff_hz = cutoff_hz;
  f.sample_rate_hz = fs;
  const double pi = 3.14159265358979323846;
  const double wa = 2 * fs * std::tan(pi * cutoff_hz / fs);  // pre-warped analog cutoff (rad/s)
  for (int k = 0; k < order / 2; ++k) {
    const double theta = pi / 2 + pi * (2 * k + 1) / (2.0 * order);
    const std::complex<double> s = wa * std::polar(1.0, theta);
    const std::complex<double> z = (2 * fs + s) / (2 * fs - s);
    Biquad b;
    b.a1 = -2 * z.real();
    b.a2 = std::norm(z);
    const double g = (1 + b.a1 + b.a2) / 4;  // numerator (1 + z^-1)^2 is 4 at z = 1
    b.b0 = g;
    b.b1 = 2 * g;
    b.b2 = g;
    f.sections.push_back(b);
  }
  if (order % 2 == 1) {
    const double z = (2 * fs - wa) / (2 * fs + wa);
    Biquad b;
    b.a1 = -z;
    const double g = (1 - z) / 2;
    b.b0 = g;
    b.b1 = g;
    f.sections.push_back(b);
  }
  return f;
}

double lowpass_gain(const LowpassFilter& f, double frequency_hz) {
  const double w = 2 * 3.14159265358979323846 * frequency_hz / f.sample_rate_hz;
  const std::complex<double> z1 = std::polar(1.0, -w), z2 = z1 * z1;
  double g = 1;
  for (const auto& s : f.sections) g *= std::abs((s.b0 + s.b1 * z1 + s.b2 * z2) / (1.0 + s.a1 * z1 + s.a2 * z2));
  return g;
}

namespace {

// One pass over `x` (contiguous), every section started in its steady state for an input held at x[0].
void sosfilt_steady(const LowpassFilter& f, std::vector<double>& x) {
  if (x.empty()) return;
  double level = x[0];
  for (const auto& s : f.sections) {
    const double dc = (s.b0 + s.b1 + s.b2) / (1 + s.a1 + s.a2);
    const double y0 = dc * level;
    double z2 = s.b2 * level - s.a2 * y0;
    double z1 = s.b1 * level - s.a1 * y0 + z2;
    for (double& v : x) {
      const double in = v;
      const double y = s.b0 * in + z1;
      z1 = s.b1 * in - s.a1 * y + z2;
      z2 = s.b2 * in - s.a2 * y;
      v = y;
    }
    level = y0;
  }
}

}  // namespace

int64_t filtfilt_padding(const LowpassFilter& f) {
  const bool odd = f.order % 2 == 1;
  return 3 * (2 * static_cast<int64_t>(f.sections.size()) + 1 - (odd ? 1 : 0));
}

void filtfilt(const LowpassFilter& f, double* x, int64_t n, int64_t stride) {
  const int64_t pad = filtfilt_padding(f);
  if (n <= pad || f.sections.empty()) return;  // too short to filter without end effects (scipy's rule)
  std::vector<double> ext(static_cast<size_t>(n + 2 * pad));
  const double first = x[0], last = x[(n - 1) * stride];
  for (int64_t i = 0; i < pad; ++i) ext[i] = 2 * first - x[(pad - i) * stride];
  for (int64_t i = 0; i < n; ++i) ext[pad + i] = x[i * stride];
  for (int64_t j = 0; j < pad; ++j) ext[pad + n + j] = 2 * last - x[(n - 2 - j) * stride];
  sosfilt_steady(f, ext);
  std::reverse(ext.begin(), ext.end());
  sosfilt_steady(f, ext);
  std::reverse(ext.begin(), ext.end());
  for (int64_t i = 0; i < n; ++i) x[i * stride] = ext[pad + i];
}

std::vector<double> filtfilt(const LowpassFilter& f, const std::vector<double>& x) {
  std::vector<double> y = x;
  filtfilt(f, y.data(), static_cast<int64_t>(y.size()));
  return y;
}

Keypoints3D filter_keypoints3d(const Keypoints3D& k, const TemporalFilterOptions& options) {
  SF_THROW_IF(!(k.fps > 0), "temporal filter: the 3D keypoints have no frame rate (fps {}); give the frame rate or "
              "turn the filter off", k.fps);
  const LowpassFilter f = butterworth_lowpass(options.order, options.cutoff_hz, k.fps);
  Keypoints3D out = k;
  const int64_t F = k.frames, K = k.num_keypoints;
  std::vector<double> run;
  auto present = [&](int64_t t, int64_t j) {
    const float* p = &k.keypoints[(t * K + j) * 3];
    return k.confidence[t * K + j] > 0 && std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
  };
  for (int64_t j = 0; j < K; ++j) {
    int64_t t = 0;
    while (t < F) {
      if (!present(t, j)) {
        ++t;
        continue;
      }
      int64_t e = t;
      while (e < F && present(e, j)) ++e;
      for (int d = 0; d < 3; ++d) {
        run.resize(static_cast<size_t>(e - t));
        for (int64_t i = t; i < e; ++i) run[i - t] = k.keypoints[(i * K + j) * 3 + d];
        filtfilt(f, run.data(), e - t);
        for (int64_t i = t; i < e; ++i) out.keypoints[(i * K + j) * 3 + d] = static_cast<float>(run[i - t]);
      }
      t = e;
    }
  }
  return out;
}

at::Tensor make_quaternions_continuous(const at::Tensor& q_in) {
  SF_CHECK(q_in.dim() >= 2 && q_in.size(-1) == 4);
  at::Tensor q = q_in.to(torch::kDouble).contiguous().clone();
  const int64_t F = q.size(0), N = q.numel() / std::max<int64_t>(1, F * 4);
  double* p = q.data_ptr<double>();
  for (int64_t t = 1; t < F; ++t)
    for (int64_t n = 0; n < N; ++n) {
      const double* a = p + ((t - 1) * N + n) * 4;
      double* b = p + (t * N + n) * 4;
      if (a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] < 0)
        for (int c = 0; c < 4; ++c) b[c] = -b[c];
    }
  return q;
}

at::Tensor filter_axis_angle_poses(const at::Tensor& poses, double fps, const TemporalFilterOptions& options) {
  SF_THROW_IF(poses.dim() != 2 || poses.size(1) % 3 != 0, "pose filter: poses have shape [{}], expected [F, 3J]",
              fmt::join(poses.sizes(), ", "));
  const LowpassFilter f = butterworth_lowpass(options.order, options.cutoff_hz, fps);
  const int64_t F = poses.size(0), J = poses.size(1) / 3;
  at::Tensor q = make_quaternions_continuous(axis_angle_to_quaternion(poses.to(torch::kDouble).reshape({F, J, 3})));
  double* p = q.data_ptr<double>();
  for (int64_t n = 0; n < J * 4; ++n) filtfilt(f, p + n, F, J * 4);
  q = q / q.norm(2, -1, true).clamp_min(1e-12);
  return quaternion_to_axis_angle(q).reshape({F, J * 3});
}

at::Tensor filter_columns(const at::Tensor& x_in, double fps, const TemporalFilterOptions& options) {
  SF_THROW_IF(x_in.dim() != 2, "filter: signal has {} dims, expected [F, D]", x_in.dim());
  const LowpassFilter f = butterworth_lowpass(options.order, options.cutoff_hz, fps);
  at::Tensor x = x_in.to(torch::kDouble).contiguous().clone();
  const int64_t F = x.size(0), D = x.size(1);
  double* p = x.data_ptr<double>();
  for (int64_t d = 0; d < D; ++d) filtfilt(f, p + d, F, D);
  return x;
}

double mean_acceleration(const at::Tensor& positions) {
  SF_CHECK(positions.dim() == 3 && positions.size(2) == 3);
  if (positions.size(0) < 3) return std::nan("");
  const at::Tensor p = positions.to(torch::kDouble);
  const int64_t F = p.size(0);
  const at::Tensor a = (p.slice(0, 2, F) - 2 * p.slice(0, 1, F - 1) + p.slice(0, 0, F - 2)).norm(2, -1);
  const at::Tensor ok = torch::isfinite(a);
  const int64_t n = ok.sum().item<int64_t>();
  if (n == 0) return std::nan("");
  return torch::where(ok, a, torch::zeros_like(a)).sum().item<double>() / static_cast<double>(n);
}

}  // namespace skelformer
