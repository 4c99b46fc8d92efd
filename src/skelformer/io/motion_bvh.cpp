#include "skelformer/io/motion_bvh.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <functional>

#include "skelformer/body/body.h"
#include "skelformer/body/family_skeleton.h"
#include "skelformer/core/check.h"
#include "skelformer/core/tensor_npy.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {

at::Tensor matrix_to_euler_zyx(const at::Tensor& R) {
  auto r = R.to(torch::kDouble);
  auto el = [&](int i, int j) { return r.select(-2, i).select(-1, j); };
  auto sy = (-el(2, 0)).clamp(-1.0, 1.0);
  auto y = torch::asin(sy);
  auto lock = sy.abs() > 1.0 - 1e-12;
  auto z = torch::where(lock, torch::zeros_like(y), torch::atan2(el(1, 0), el(0, 0)));
  auto x = torch::where(lock, torch::atan2(-el(1, 2), el(1, 1)), torch::atan2(el(2, 1), el(2, 2)));
  return torch::stack({z, y, x}, -1);
}

namespace {

constexpr int64_t kBlock = 1024;  // frames converted at a time: the temporaries stay one block's

// A skeleton's BVH joints in depth-first order (children in index order), without values; `index` lists the
// skeleton's joint of each file joint.
struct BvhSkeleton {
  BvhMotion m;
  at::Tensor index;  // [J] int64
};

BvhSkeleton bvh_skeleton(const at::Tensor& rest_joints, const std::vector<int64_t>& parents,
                         const std::vector<std::string>& names, int64_t frames, double fps,
                         const BvhExportOptions& opt) {
  const int64_t J = static_cast<int64_t>(parents.size());
  check_shape(rest_joints, {Dim("J", J), 3}, "rest_joints", "BVH export");
  SF_THROW_IF(static_cast<int64_t>(names.size()) != J, "BVH export: {} joint names for {} joints", names.size(), J);
  SF_THROW_IF(!(fps > 0), "BVH export: the frame rate must be > 0, got {}", fps);
  SF_THROW_IF(!(opt.units_per_metre > 0), "BVH export: units_per_metre must be > 0");
  std::vector<std::vector<int64_t>> children(J);
  for (int64_t j = 1; j < J; ++j) {
    SF_THROW_IF(parents[j] < 0 || parents[j] >= j, "BVH export: joint {} has parent {} (expected one before it)", j,
                parents[j]);
    children[parents[j]].push_back(j);
  }
  SF_THROW_IF(J == 0 || parents[0] != -1, "BVH export: joint 0 must be the root");
  std::vector<int64_t> order;  // depth-first, children in index order
  std::function<void(int64_t)> visit = [&](int64_t j) {
    order.push_back(j);
    for (int64_t c : children[j]) visit(c);
  };
  visit(0);
  auto rest = rest_joints.to(torch::kCPU, torch::kDouble).contiguous();
  auto ra = rest.accessor<double, 2>();
  const double u = opt.units_per_metre;
  BvhSkeleton s;
  BvhMotion& m = s.m;
  m.frame_time = 1.0 / fps;
  m.num_frames = frames;
  std::vector<int> file_index(J);
  for (size_t i = 0; i < order.size(); ++i) file_index[order[i]] = static_cast<int>(i);
  int channel = 0;
  for (int64_t j : order) {
    BvhJoint b;
    b.name = names[j];
    b.parent = j == 0 ? -1 : file_index[parents[j]];
    for (int k = 0; k < 3; ++k) b.offset[k] = j == 0 ? 0.0 : u * (ra[j][k] - ra[parents[j]][k]);
    if (j == 0) b.channels = {BvhChannel::kXposition, BvhChannel::kYposition, BvhChannel::kZposition};
    b.channels.insert(b.channels.end(), {BvhChannel::kZrotation, BvhChannel::kYrotation, BvhChannel::kXrotation});
    b.channel_start = channel;
    channel += static_cast<int>(b.channels.size());
    if (children[j].empty()) {
      b.has_end_site = true;
      for (int k = 0; k < 3; ++k) b.end_offset[k] = 0.5 * b.offset[k];
    }
    m.joints.push_back(std::move(b));
  }
  m.num_channels = channel;
  m.values.resize(static_cast<size_t>(frames * channel));
  s.index = torch::tensor(order, torch::kLong);
  return s;
}

// The values of frames [first, first + n) into s.m.values: the root position, then Z, Y, X degrees per joint in
// file order, from their local rotations [n, J, 3, 3] and root positions [n, 3] (metres).
void put_bvh_values(BvhSkeleton& s, const at::Tensor& rotations, const at::Tensor& root_positions, int64_t first,
                    double units_per_metre) {
  SF_THROW_IF(!torch::isfinite(rotations).all().item<bool>() || !torch::isfinite(root_positions).all().item<bool>(),
              "BVH export: the rotations or root positions hold NaN or infinite values");
  const int64_t n = rotations.size(0), J = rotations.size(1);
  auto euler = matrix_to_euler_zyx(rotations.index_select(1, s.index)) * (180.0 / M_PI);  // [n, J, 3]
  auto values = torch::cat({root_positions.to(torch::kDouble) * units_per_metre, euler.reshape({n, 3 * J})}, 1)
                    .contiguous();
  std::copy_n(values.data_ptr<double>(), values.numel(), s.m.values.begin() + first * s.m.num_channels);
}

}  // namespace

BvhMotion skeleton_motion_to_bvh(const at::Tensor& rotations, const at::Tensor& root_positions,
                                 const at::Tensor& rest_joints, const std::vector<int64_t>& parents,
                                 const std::vector<std::string>& names, double fps, const BvhExportOptions& opt) {
  const int64_t J = static_cast<int64_t>(parents.size());
  check_shape(rotations, {"F", Dim("J", J), 3, 3}, "rotations", "BVH export");
  const int64_t F = rotations.size(0);
  check_shape(root_positions, {Dim("F", F), 3}, "root_positions", "BVH export");
  BvhSkeleton s = bvh_skeleton(rest_joints, parents, names, F, fps, opt);
  for (int64_t a = 0; a < F; a += kBlock) {
    const int64_t n = std::min(kBlock, F - a);
    put_bvh_values(s, rotations.narrow(0, a, n), root_positions.narrow(0, a, n), a, opt.units_per_metre);
  }
  return std::move(s.m);
}

BvhMotion motion_to_bvh(const MotionSequence& motion, const BodyModel& body, const BvhExportOptions& opt) {
  const int64_t J = body.num_joints(), F = motion.num_frames();
  auto betas = motion.betas.numel() > 0 ? motion.betas.to(torch::kDouble).view({1, -1})
                                        : torch::zeros({1, body.num_betas()}, torch::kDouble);
  auto rest = rest_joints(body, betas.to(body.v_template.dtype())).squeeze(0).to(torch::kCPU, torch::kDouble);
  check_shape(motion.trans, {Dim("F", F), 3}, "trans", "BVH export");
  BvhSkeleton s = bvh_skeleton(rest, body.parents, family_joint_names(body.family), F, motion.fps, opt);
  // A block of frames at a time: the rotations and their Euler angles of a long motion are never all held.
  for (int64_t a = 0; a < F; a += kBlock) {
    const int64_t n = std::min(kBlock, F - a);
    auto poses = convert_poses(motion.poses.narrow(0, a, n), BodyFamily::kSMPLH, body.family);  // [n, 3J]
    auto R = axis_angle_to_matrix(poses.reshape({n, J, 3}).to(torch::kDouble));
    auto root = rest[0].unsqueeze(0) + motion.trans.narrow(0, a, n).to(torch::kDouble);
    put_bvh_values(s, R, root, a, opt.units_per_metre);
  }
  return std::move(s.m);
}

}  // namespace skelformer
