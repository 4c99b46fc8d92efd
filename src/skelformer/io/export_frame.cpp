#include "skelformer/io/export_frame.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>

#include "skelformer/body/body.h"
#include "skelformer/body/family_skeleton.h"
#include "skelformer/core/check.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

const char* const kAxisNames[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};

std::array<double, 3> axis_vector(int i) {
  std::array<double, 3> a{0, 0, 0};
  a[i / 2] = i % 2 == 0 ? 1.0 : -1.0;
  return a;
}

double dot(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

int64_t joint_index(const std::vector<std::string>& names, const std::string& name) {
  auto it = std::find(names.begin(), names.end(), name);
  SF_THROW_IF(it == names.end(), "export frame: the skeleton has no joint '{}' (needed for the up direction and the "
              "floor)", name);
  return static_cast<int64_t>(it - names.begin());
}

std::string vector_text(const std::array<double, 3>& v) {
  return fmt::format("({:.3f}, {:.3f}, {:.3f})", v[0], v[1], v[2]);
}

}  // namespace

std::string ExportFrame::describe() const {
  std::string up_text;
  for (int i = 0; i < 6; ++i)
    if (dot(up, axis_vector(i)) > 1.0 - 1e-12) up_text = kAxisNames[i];
  if (up_text.empty()) up_text = vector_text(up);
  std::string s = fmt::format("up {} ({}", up_text, up_source);
  if (up_source.rfind("auto", 0) == 0) s += fmt::format(", estimate {:.1f} deg from the axis", estimate_angle_degrees);
  s += ") -> +Y";
  s += floor ? fmt::format(", floor shift {:+.4f} m (lowest foot joint at y = 0)", offset[1]) : ", no floor shift";
  return s;
}

std::array<double, 3> parse_up_axis(const std::string& text, const std::string& what) {
  std::string t = text;
  if (t.size() == 1) t = "+" + t;
  for (int i = 0; i < 6; ++i)
    if (t == kAxisNames[i]) return axis_vector(i);
  SF_THROW("{}: unknown up axis '{}' (expected +x, -x, +y, -y, +z, -z or auto)", what, text);
}

at::Tensor up_to_y_rotation(const std::array<double, 3>& up_in) {
  const double n = std::sqrt(dot(up_in, up_in));
  SF_THROW_IF(!(n > 1e-12) || !std::isfinite(n), "export frame: the up direction {} is not a direction",
              vector_text(up_in));
  const std::array<double, 3> u{up_in[0] / n, up_in[1] / n, up_in[2] / n};
  const double c = u[1];  // cos of the angle to +Y
  if (c < -1.0 + 1e-12) return torch::diag(torch::tensor({1.0, -1.0, -1.0}, torch::kDouble));  // 180 deg about X
  // Axis u x Y = (-u_z, 0, u_x), |axis| = sin; Rodrigues with k = axis / sin.
  auto axis = torch::tensor({-u[2], 0.0, u[0]}, torch::kDouble);
  const double s = axis.norm().item<double>();
  if (s < 1e-15) return torch::eye(3, torch::kDouble);
  const double angle = std::atan2(s, c);
  return axis_angle_to_matrix(axis / s * angle);
}

ExportFrame export_frame_from_joints(const at::Tensor& joints_in, const std::vector<std::string>& names,
                                     const ExportFrameOptions& opt) {
  SF_THROW_IF(!joints_in.defined() || joints_in.dim() != 3 || joints_in.size(2) != 3 || joints_in.size(0) < 1 ||
                  joints_in.size(1) != static_cast<int64_t>(names.size()),
              "export frame: joints must be [F >= 1, {}, 3]", names.size());
  auto joints = joints_in.detach().to(torch::kCPU, torch::kDouble);
  SF_THROW_IF(!torch::isfinite(joints).all().item<bool>(), "export frame: the joints hold NaN or infinite values");
  ExportFrame f;
  if (opt.up == "auto") {
    auto d = joints.select(1, joint_index(names, "neck")) - joints.select(1, joint_index(names, "pelvis"));  // [F, 3]
    auto mean = (d / d.norm(2, -1, true).clamp_min(1e-12)).mean(0);
    const double n = mean.norm().item<double>();
    SF_THROW_IF(n < 1e-3, "export frame: the pelvis -> neck directions cancel out over the sequence; give --up");
    std::array<double, 3> est{mean[0].item<double>() / n, mean[1].item<double>() / n, mean[2].item<double>() / n};
    int best = 0;
    for (int i = 1; i < 6; ++i)
      if (dot(est, axis_vector(i)) > dot(est, axis_vector(best))) best = i;
    f.estimate_angle_degrees = std::acos(std::clamp(dot(est, axis_vector(best)), -1.0, 1.0)) * 180.0 / M_PI;
    if (f.estimate_angle_degrees <= opt.snap_degrees) {
      f.up = axis_vector(best);
      f.up_source = fmt::format("auto, snapped to {}", kAxisNames[best]);
    } else {
      f.up = est;
      f.up_source = fmt::format("auto, not snapped: nearest axis {}", kAxisNames[best]);
    }
  } else {
    f.up = parse_up_axis(opt.up, "export frame");
    f.up_source = "given";
  }
  f.rotation = up_to_y_rotation(f.up);
  f.floor = opt.floor;
  if (opt.floor) {
    auto feet = torch::tensor({joint_index(names, "left_ankle"), joint_index(names, "right_ankle"),
                               joint_index(names, "left_foot"), joint_index(names, "right_foot")},
                              torch::kLong);
    auto height = torch::matmul(joints.index_select(1, feet), f.rotation[1]);  // export y of the foot joints
    f.offset[1] = -height.min().item<double>();
  }
  return f;
}

at::Tensor apply_export_frame(const ExportFrame& f, const at::Tensor& points) {
  SF_THROW_IF(!points.defined() || points.size(-1) != 3, "export frame: points must be [..., 3]");
  auto p = points.to(torch::kDouble);
  auto o = torch::tensor({f.offset[0], f.offset[1], f.offset[2]}, p.options());
  return torch::matmul(p, f.rotation.to(p.device()).transpose(0, 1)) + o;
}

namespace {
// The sequence's FK joints [F, J, 3] float64 on `body` (no vertices).
at::Tensor motion_joints(const MotionSequence& m, const BodyModel& body) {
  torch::NoGradGuard no_grad;
  auto betas = m.betas.numel() > 0 ? m.betas.to(torch::kDouble).view({-1})
                                   : torch::zeros({body.num_betas()}, torch::kDouble);  // shared by every frame
  return joints_axis_angle(body, m.poses.to(torch::kDouble), betas, m.trans.to(torch::kDouble), false);
}
}  // namespace

ExportFrame export_frame_for_motion(const MotionSequence& motion, const BodyModel& body,
                                    const ExportFrameOptions& options) {
  SF_THROW_IF(motion.num_frames() < 1, "export frame: the motion has no frames");
  return export_frame_from_joints(motion_joints(motion, body), family_joint_names(body.family), options);
}

MotionSequence to_export_frame(const MotionSequence& motion, const BodyModel& body, const ExportFrame& f) {
  const int64_t F = motion.num_frames();
  SF_THROW_IF(F < 1, "export frame: the motion has no frames");
  torch::NoGradGuard no_grad;
  MotionSequence out = motion;
  auto E = f.rotation.to(torch::kDouble);
  auto poses = motion.poses.to(torch::kDouble).clone();
  auto R0 = axis_angle_to_matrix(poses.slice(1, 0, 3));  // [F, 3, 3]
  poses.slice(1, 0, 3).copy_(matrix_to_axis_angle(torch::matmul(E, R0)));
  out.poses = poses;
  if (motion.poses_as_stored.defined()) {  // the same root rows in the file's own layout
    auto stored = motion.poses_as_stored.to(torch::kDouble).clone();
    stored.slice(1, 0, 3).copy_(poses.slice(1, 0, 3));
    out.poses_as_stored = stored;
  }
  auto betas = motion.betas.numel() > 0 ? motion.betas.to(torch::kDouble).view({1, -1})
                                        : torch::zeros({1, body.num_betas()}, torch::kDouble);
  auto J0 = rest_joints(body, betas).to(torch::kCPU, torch::kDouble)[0][0];  // [3], in float64 as the FK
  out.trans = apply_export_frame(f, motion.trans.to(torch::kDouble) + J0) - J0;
  if (motion.joints.defined()) out.joints = apply_export_frame(f, motion.joints).to(motion.joints.scalar_type());
  if (motion.vertices.defined())
    out.vertices = apply_export_frame(f, motion.vertices).to(motion.vertices.scalar_type());
  return out;
}

}  // namespace skelformer
