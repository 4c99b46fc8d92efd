#include "skelformer/train/pose_statistics.h"

#include <torch/torch.h>

#include <cmath>

#include "skelformer/core/check.h"
#include "skelformer/core/tensor_npy.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

constexpr double kDeg = M_PI / 180.0;

// XYZ Euler limits (degrees, min/max) of the centre and left joints; right joints are mirrored.
struct Limit {
  int joint;
  double x0, x1, y0, y1, z0, z1;
};
const Limit kLimits[] = {
    {1, -110, 30, -35, 35, -15, 45},   // L hip (x: flexion forward is negative)
    {3, -15, 30, -20, 20, -15, 15},    // spine1 (x: forward bend positive)
    {4, 0, 135, -3, 3, -3, 3},         // L knee
    {6, -10, 25, -15, 15, -10, 10},    // spine2
    {7, -25, 45, -20, 20, -15, 15},    // L ankle
    {9, -10, 20, -15, 15, -10, 10},    // spine3
    {10, -20, 20, -5, 5, -5, 5},       // L foot
    {12, -30, 40, -40, 40, -25, 25},   // neck
    {13, -10, 10, -20, 15, -15, 25},   // L collar
    {15, -30, 30, -40, 40, -20, 20},   // head
    {16, -60, 60, -100, 40, -80, 60},  // L shoulder (z: raise arm, y: swing backwards)
    {18, -45, 45, -140, 0, -5, 5},     // L elbow (y: flexion forward)
    {20, -45, 45, -30, 30, -60, 60},   // L wrist
};

}  // namespace

at::Tensor mean_pose(const at::Tensor& rotations) {
  SF_THROW_IF(rotations.dim() != 4 || rotations.size(2) != 3 || rotations.size(3) != 3 || rotations.size(0) == 0,
              "mean_pose: rotations must be [N > 0, J, 3, 3], got {}", shape_string(rotations.sizes()));
  auto q = matrix_to_quaternion(rotations.to(torch::kDouble)).transpose(0, 1);  // [J, N, 4]
  return quaternion_to_matrix(average_quaternions(q)).to(rotations.dtype());    // [J, 3, 3]
}

at::Tensor smplh_joint_limits() {
  auto lim = torch::zeros({kSmplhJoints, 3, 2}, torch::kDouble);
  const auto& perm = smplh_flip_permutation();
  for (const auto& l : kLimits) {
    double v[3][2] = {{l.x0, l.x1}, {l.y0, l.y1}, {l.z0, l.z1}};
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 2; ++b) lim[l.joint][a][b] = v[a][b] * kDeg;
    const int64_t r = perm[l.joint];
    if (r != l.joint) {  // mirror: x kept, y and z negated (ranges flipped)
      lim[r][0][0] = l.x0 * kDeg, lim[r][0][1] = l.x1 * kDeg;
      lim[r][1][0] = -l.y1 * kDeg, lim[r][1][1] = -l.y0 * kDeg;
      lim[r][2][0] = -l.z1 * kDeg, lim[r][2][1] = -l.z0 * kDeg;
    }
  }
  return lim.to(torch::kFloat);
}

at::Tensor euler_xyz_to_matrix(const at::Tensor& a) {
  auto x = a.select(-1, 0), y = a.select(-1, 1), z = a.select(-1, 2);
  auto ex = torch::zeros_like(a), ey = torch::zeros_like(a), ez = torch::zeros_like(a);
  ex.select(-1, 0).copy_(x), ey.select(-1, 1).copy_(y), ez.select(-1, 2).copy_(z);
  return torch::matmul(torch::matmul(axis_angle_to_matrix(ex), axis_angle_to_matrix(ey)), axis_angle_to_matrix(ez));
}

at::Tensor random_hand_poses(int64_t n, const at::Tensor& rest_joints) {
  SF_THROW_IF(rest_joints.dim() != 2 || rest_joints.size(0) != kSmplhJoints || rest_joints.size(1) != 3,
              "random_hand_poses: rest_joints must be [52, 3], got {}", shape_string(rest_joints.sizes()));
  auto J = rest_joints.to(torch::kFloat).cpu();
  auto normal = torch::tensor({0.0f, -1.0f, 0.0f});
  // Axes per hand joint [30, 3]: flexion axis from the bone (joint -> next joint; the tip joint reuses its parent's
  // bone), spread axis = palm normal.
  std::vector<at::Tensor> axes;
  for (int h = 0; h < 2; ++h)
    for (int f = 0; f < 5; ++f)
      for (int k = 0; k < 3; ++k) {
        const int64_t base = 22 + 15 * h + 3 * f;
        const int64_t j = base + std::min(k, 1);
        auto d = J[j + 1] - J[j];
        auto axis = torch::cross(d, normal, 0);
        axes.push_back(axis / axis.norm().clamp_min(1e-9));
      }
  auto flex_axes = torch::stack(axes);  // [30, 3]
  // Grip per sample, curl per finger.
  auto grip = torch::rand({n, 1, 1}) * 1.15 - 0.15;              // [n, 1, 1]
  auto curl = (grip + torch::randn({n, 2, 5}) * 0.2).clamp(-0.2, 1.0);  // [n, hand, finger]
  auto max_flex = torch::tensor({80.0f, 100.0f, 70.0f}) * kDeg;  // per finger joint
  auto scale = 0.8 + 0.2 * torch::rand({n, 2, 5, 3});
  auto flex = curl.unsqueeze(-1) * max_flex * scale;             // [n, 2, 5, 3]
  // The thumb bends less at its base.
  flex.select(2, 4).mul_(torch::tensor({0.5f, 0.8f, 0.8f}));
  auto aa = flex.reshape({n, 30, 1}) * flex_axes.unsqueeze(0);  // [n, 30, 3]
  // Knuckle spread about the palm normal (first joint of each finger only), opposite signs on the two hands.
  auto spread = torch::randn({n, 2, 5}) * (8.0 * kDeg);
  auto spread_aa = torch::zeros({n, 2, 5, 3, 3});
  spread_aa.select(3, 0).copy_(spread.unsqueeze(-1) * normal.view({1, 1, 1, 3}));
  aa = aa + spread_aa.reshape({n, 30, 3});
  return axis_angle_to_matrix(aa);
}

at::Tensor random_body_poses(int64_t n, const at::Tensor& rest_joints) {
  auto lim = smplh_joint_limits();  // [52, 3, 2]
  auto lo = lim.select(-1, 0), hi = lim.select(-1, 1);
  auto angles = lo + (hi - lo) * torch::rand({n, kSmplhJoints, 3});
  auto R = euler_xyz_to_matrix(angles);  // hand joints have zero limits: identity
  R.slice(1, 22, 52).copy_(random_hand_poses(n, rest_joints));
  return R;
}

}  // namespace skelformer
