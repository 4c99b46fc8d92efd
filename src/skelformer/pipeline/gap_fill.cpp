#include "skelformer/pipeline/gap_fill.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "skelformer/core/check.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {

std::string frame_issue_name(FrameIssue issue) {
  switch (issue) {
    case FrameIssue::kNone: return "";
    case FrameIssue::kNoPerson: return "no person";
    case FrameIssue::kFewKeypoints: return "too few keypoints";
    case FrameIssue::kPoorFit: return "poor fit";
  }
  return "unknown";
}

std::string FrameGap::describe(double fps) const {
  std::string s = fmt::format("frames {}-{} ({}, {:.2f} s): {}", begin, end - 1, frames(),
                              fps > 0 ? frames() / fps : 0.0,
                              filled ? std::string("filled") : fmt::format("held (frame {})", hold_frame));
  for (size_t i = 0; i < issues.size(); ++i)
    s += fmt::format("{} {} {}", i == 0 ? ";" : ",", frame_issue_name(issues[i].first), issues[i].second);
  return s;
}

std::vector<FrameGap> find_gaps(const std::vector<FrameIssue>& issues, double fps, const GapPolicy& policy) {
  SF_THROW_IF(!(fps > 0), "gap filling: frame rate {} (expected > 0)", fps);
  const int64_t F = static_cast<int64_t>(issues.size());
  int64_t first_valid = -1;
  for (int64_t t = 0; t < F && first_valid < 0; ++t)
    if (issues[t] == FrameIssue::kNone) first_valid = t;
  std::vector<FrameGap> gaps;
  int64_t t = 0;
  while (t < F) {
    if (issues[t] == FrameIssue::kNone) {
      ++t;
      continue;
    }
    FrameGap g;
    g.begin = t;
    std::map<FrameIssue, int64_t> count;
    while (t < F && issues[t] != FrameIssue::kNone) ++count[issues[t++]];
    g.end = t;
    for (const auto& [issue, n] : count) g.issues.emplace_back(issue, n);
    std::stable_sort(g.issues.begin(), g.issues.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
    const bool inner = g.begin > 0 && g.end < F;
    g.filled = inner && g.frames() / fps <= policy.max_fill_seconds + 1e-9;
    if (!g.filled) g.hold_frame = g.begin > 0 ? g.begin - 1 : (first_valid >= 0 ? first_valid : -1);
    gaps.push_back(std::move(g));
  }
  return gaps;
}

void slerp(const double* q0, const double* q1_in, double u, double* out) {
  double q1[4] = {q1_in[0], q1_in[1], q1_in[2], q1_in[3]};
  double d = q0[0] * q1[0] + q0[1] * q1[1] + q0[2] * q1[2] + q0[3] * q1[3];
  if (d < 0) {  // the shorter arc: q and -q are the same rotation
    for (double& v : q1) v = -v;
    d = -d;
  }
  double w0 = 1 - u, w1 = u;
  if (d < 1 - 1e-9) {
    const double theta = std::acos(std::min(1.0, d)), s = std::sin(theta);
    w0 = std::sin((1 - u) * theta) / s;
    w1 = std::sin(u * theta) / s;
  }
  double n = 0;
  for (int c = 0; c < 4; ++c) out[c] = w0 * q0[c] + w1 * q1[c], n += out[c] * out[c];
  n = std::sqrt(n);
  for (int c = 0; c < 4; ++c) out[c] /= n;
}

void fill_gaps(at::Tensor& poses, at::Tensor& trans, const std::vector<FrameGap>& gaps) {
  if (gaps.empty()) return;
  SF_CHECK(poses.dim() == 2 && poses.size(1) % 3 == 0 && trans.dim() == 2 && trans.size(1) == 3 &&
           trans.size(0) == poses.size(0));
  const int64_t F = poses.size(0), J = poses.size(1) / 3;
  for (const auto& g : gaps)
    SF_THROW_IF(!g.filled && g.hold_frame < 0, "gap filling: no frame of the {} was solved from data, nothing to fill "
                "the gaps with", F);
  poses = poses.to(torch::kDouble).contiguous();
  trans = trans.to(torch::kDouble).contiguous();
  at::Tensor q = axis_angle_to_quaternion(poses.reshape({F, J, 3})).contiguous();  // [F, J, 4]
  double* qp = q.data_ptr<double>();
  double* tp = trans.data_ptr<double>();
  for (const auto& g : gaps) {
    if (g.filled) {
      const int64_t a = g.begin - 1, b = g.end;
      SF_CHECK(a >= 0 && b < F);
      for (int64_t t = g.begin; t < g.end; ++t) {
        const double u = static_cast<double>(t - a) / static_cast<double>(b - a);
        for (int64_t j = 0; j < J; ++j) slerp(qp + (a * J + j) * 4, qp + (b * J + j) * 4, u, qp + (t * J + j) * 4);
        for (int d = 0; d < 3; ++d) tp[t * 3 + d] = (1 - u) * tp[a * 3 + d] + u * tp[b * 3 + d];
      }
    } else {
      for (int64_t t = g.begin; t < g.end; ++t) {
        std::copy(qp + g.hold_frame * J * 4, qp + (g.hold_frame + 1) * J * 4, qp + t * J * 4);
        std::copy(tp + g.hold_frame * 3, tp + g.hold_frame * 3 + 3, tp + t * 3);
      }
    }
  }
  // Only the gaps' frames change: the others keep their exact axis-angle values.
  at::Tensor filled = quaternion_to_axis_angle(q).reshape({F, J * 3});
  for (const auto& g : gaps) poses.slice(0, g.begin, g.end).copy_(filled.slice(0, g.begin, g.end));
}

}  // namespace skelformer
