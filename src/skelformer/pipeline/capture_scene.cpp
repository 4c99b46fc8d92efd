#include "skelformer/pipeline/capture_scene.h"

#include <torch/torch.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/io/export_frame.h"
#include "skelformer/keypoints/layout.h"

namespace skelformer {
namespace {

constexpr double kPi = 3.14159265358979323846;

at::Tensor to_tensor(const Eigen::Vector3d& v) { return torch::tensor({v.x(), v.y(), v.z()}, torch::kDouble); }
Eigen::Vector3d to_eigen(const at::Tensor& t) {
  auto c = t.to(torch::kDouble).contiguous();
  return {c[0].item<double>(), c[1].item<double>(), c[2].item<double>()};
}
double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / kPi;
}

// The layout's indices of the named keypoints it has.
std::vector<int> indices_of(const Keypoints3D& k, const std::vector<std::string>& names) {
  std::vector<int> out;
  const std::vector<std::string> layouts = layout_names();
  if (std::find(layouts.begin(), layouts.end(), k.layout) == layouts.end()) return out;
  const auto& layout = get_layout(k.layout);
  for (const auto& n : names)
    if (int i = layout.index(n); i >= 0 && i < k.num_keypoints) out.push_back(i);
  return out;
}

bool point(const Keypoints3D& k, int64_t t, int j, Eigen::Vector3d* p) {
  const float* v = &k.keypoints[(t * k.num_keypoints + j) * 3];
  if (!(k.confidence[t * k.num_keypoints + j] > 0) || !std::isfinite(v[0]) || !std::isfinite(v[1]) ||
      !std::isfinite(v[2]))
    return false;
  *p = Eigen::Vector3d(v[0], v[1], v[2]);
  return true;
}

bool centroid(const Keypoints3D& k, int64_t t, const std::vector<int>& idx, Eigen::Vector3d* c) {
  Eigen::Vector3d s = Eigen::Vector3d::Zero(), p;
  int n = 0;
  for (int j : idx)
    if (point(k, t, j, &p)) s += p, ++n;
  if (n == 0) return false;
  *c = s / n;
  return true;
}

const std::vector<std::string> kHead = {"nose", "left_eye", "right_eye", "left_ear", "right_ear", "head_top"};
const std::vector<std::string> kFeet = {"left_ankle", "right_ankle", "left_heel", "right_heel", "left_big_toe",
                                        "right_big_toe", "left_small_toe", "right_small_toe"};
const std::vector<std::string> kSoles = {"left_heel", "right_heel", "left_big_toe", "right_big_toe",
                                         "left_small_toe", "right_small_toe"};
const std::vector<std::string> kAnkles = {"left_ankle", "right_ankle"};

}  // namespace

at::Tensor camera_up_direction(const std::vector<Camera>& cameras) {
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  for (const auto& c : cameras) s += c.R.transpose() * Eigen::Vector3d(0, -1, 0);
  if (cameras.empty() || s.norm() < 1e-9) return {};
  return to_tensor(s.normalized());
}

at::Tensor body_up_direction(const Keypoints3D& k) {
  const auto head = indices_of(k, kHead), feet = indices_of(k, kFeet);
  if (head.empty() || feet.empty()) return {};
  Eigen::Vector3d s = Eigen::Vector3d::Zero(), h, f;
  int64_t n = 0;
  for (int64_t t = 0; t < k.frames; ++t) {
    if (!centroid(k, t, head, &h) || !centroid(k, t, feet, &f)) continue;
    const Eigen::Vector3d d = h - f;
    if (d.norm() < 0.3) continue;  // a collapsed or half-seen body says nothing about up
    s += d.normalized();
    ++n;
  }
  if (n < 3 || s.norm() < 1e-9) return {};
  return to_tensor(s.normalized());
}

double floor_height_along(const Keypoints3D& k, const at::Tensor& up_t) {
  const Eigen::Vector3d up = to_eigen(up_t);
  const auto soles = indices_of(k, kSoles), ankles = indices_of(k, kAnkles);
  std::vector<double> lows;
  Eigen::Vector3d p;
  for (int64_t t = 0; t < k.frames; ++t) {
    double low = INFINITY;
    for (int j : soles)
      if (point(k, t, j, &p)) low = std::min(low, up.dot(p));
    if (!std::isfinite(low))
      for (int j : ankles)
        if (point(k, t, j, &p)) low = std::min(low, up.dot(p));
    if (std::isfinite(low)) lows.push_back(low);
  }
  if (lows.empty()) return std::nan("");
  std::sort(lows.begin(), lows.end());
  const double pos = 0.05 * static_cast<double>(lows.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double frac = pos - static_cast<double>(i);
  return i + 1 < lows.size() ? lows[i] * (1 - frac) + lows[i + 1] * frac : lows[i];
}

std::string format_direction(const at::Tensor& up_t) {
  if (!up_t.defined()) return "none";
  const Eigen::Vector3d v = to_eigen(up_t);
  const char* names = "xyz";
  for (int a = 0; a < 3; ++a)
    if (std::abs(std::abs(v[a]) - 1) < 1e-12) return fmt::format("{}{}", v[a] > 0 ? '+' : '-', names[a]);
  return fmt::format("({:.3f}, {:.3f}, {:.3f})", v.x(), v.y(), v.z());
}

CaptureScene estimate_capture_scene(const std::vector<Camera>& cameras, const Keypoints3D& keypoints,
                                    const std::string& up_flag, bool estimate_floor) {
  CaptureScene s;
  s.camera_up = camera_up_direction(cameras);
  s.body_up = body_up_direction(keypoints);
  if (up_flag != "auto") {
    const auto a = parse_up_axis(up_flag, "--up");  // io/export_frame.h: the same axis names as `export --up`
    s.up = torch::tensor({a[0], a[1], a[2]}, torch::kDouble);
    s.up_source = "--up " + up_flag;
  } else {
    Eigen::Vector3d u;
    std::string source;
    if (s.camera_up.defined() && s.body_up.defined()) {
      const Eigen::Vector3d c = to_eigen(s.camera_up), b = to_eigen(s.body_up);
      const double a = angle_deg(c, b);
      if (a <= 30) {
        u = (c + b).normalized();
        source = "cameras + body";
      } else {
        log_warn(fmt::format("capture: the cameras' up direction {} and the body's feet-to-head direction {} are {:.0f} "
                             "degrees apart; using the cameras' (give --up to choose)", format_direction(s.camera_up),
                             format_direction(s.body_up), a));
        u = c;
        source = "cameras (body disagrees)";
      }
    } else if (s.camera_up.defined()) {
      u = to_eigen(s.camera_up);
      source = "cameras";
    } else if (s.body_up.defined()) {
      u = to_eigen(s.body_up);
      source = "body";
    } else {
      u = Eigen::Vector3d(0, 0, 1);
      source = "default +z (no cameras, no body)";
    }
    int best = 0;
    for (int a = 1; a < 3; ++a)
      if (std::abs(u[a]) > std::abs(u[best])) best = a;
    Eigen::Vector3d axis = Eigen::Vector3d::Zero();
    axis[best] = u[best] > 0 ? 1 : -1;
    if (angle_deg(u, axis) <= 15) {
      source += fmt::format(", snapped to {} ({:.1f} degrees away)", format_direction(to_tensor(axis)),
                            angle_deg(u, axis));
      u = axis;
    }
    s.up = to_tensor(u);
    s.up_source = source;
  }
  if (estimate_floor) {
    const double h = floor_height_along(keypoints, s.up);
    if (std::isfinite(h)) {
      s.floor_height = h;
      s.floor_estimated = true;
    } else {
      log_warn("capture: no foot keypoint was triangulated; the floor stays at height 0");
    }
  }
  return s;
}

}  // namespace skelformer
