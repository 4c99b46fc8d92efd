#include "skelformer/train/bvh_retarget.h"

#include <torch/torch.h>

#include <cmath>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

// A direction on each skeleton: SMPL+H joint `a` -> `b` (a < 0: the world axis `axis`), and BVH joint `from` ->
// `to` (to ending in ":end" = the joint's End Site; empty from: the world axis).
struct Direction {
  int a, b;
  const char* from;
  const char* to;
  double weight;
};
struct JointMap {
  int smpl;
  const char* bvh;        // source joint whose world rotation drives the SMPL joint
  Direction d1;
  Direction d2;           // weight 0 = unused
};

constexpr Direction kNone{0, 0, "", "", 0.0};
constexpr Direction kUp{-1, 1, "", "+y", 0.3};  // weak "stay upright / palm down" twist reference

// CMU 31-joint skeleton (cgspeed conversion) -> SMPL+H body joints 0..21.
const JointMap kCmuMap[] = {
    {0, "Hips", {2, 1, "RightUpLeg", "LeftUpLeg", 1.0}, {0, 6, "Hips", "Spine1", 1.0}},
    {1, "LeftUpLeg", {1, 4, "LeftUpLeg", "LeftLeg", 1.0}, kNone},
    {2, "RightUpLeg", {2, 5, "RightUpLeg", "RightLeg", 1.0}, kNone},
    {3, "LowerBack", {3, 6, "LowerBack", "Spine", 1.0}, kNone},
    {4, "LeftLeg", {4, 7, "LeftLeg", "LeftFoot", 1.0}, kNone},
    {5, "RightLeg", {5, 8, "RightLeg", "RightFoot", 1.0}, kNone},
    {6, "Spine", {6, 9, "Spine", "Spine1", 1.0}, kNone},
    {7, "LeftFoot", {7, 10, "LeftFoot", "LeftToeBase", 1.0}, kNone},
    {8, "RightFoot", {8, 11, "RightFoot", "RightToeBase", 1.0}, kNone},
    {9, "Spine1", {9, 12, "Spine1", "Neck1", 1.0}, kNone},
    {10, "LeftToeBase", {7, 10, "LeftFoot", "LeftToeBase", 1.0}, kNone},
    {11, "RightToeBase", {8, 11, "RightFoot", "RightToeBase", 1.0}, kNone},
    {12, "Neck1", {12, 15, "Neck1", "Head", 1.0}, kNone},
    {13, "LeftShoulder", {13, 16, "LeftShoulder", "LeftArm", 1.0}, kNone},
    {14, "RightShoulder", {14, 17, "RightShoulder", "RightArm", 1.0}, kNone},
    {15, "Head", {12, 15, "Head", "Head:end", 1.0}, kNone},
    {16, "LeftArm", {16, 18, "LeftArm", "LeftForeArm", 1.0}, kNone},
    {17, "RightArm", {17, 19, "RightArm", "RightForeArm", 1.0}, kNone},
    {18, "LeftForeArm", {18, 20, "LeftForeArm", "LeftHand", 1.0}, kNone},
    {19, "RightForeArm", {19, 21, "RightForeArm", "RightHand", 1.0}, kNone},
    {20, "LeftHand", {20, 25, "LeftHand", "LeftHandIndex1", 1.0}, kUp},
    {21, "RightHand", {21, 40, "RightHand", "RightHandIndex1", 1.0}, kUp},
};

at::Tensor unit(const at::Tensor& v) { return v / v.norm().clamp_min(1e-12); }

// Minimal rotation taking unit a onto unit b: [3, 3].
at::Tensor minimal_rotation(const at::Tensor& a, const at::Tensor& b) {
  auto axis = torch::cross(a, b, 0);
  double s = axis.norm().item<double>(), c = torch::dot(a, b).item<double>();
  if (s < 1e-12) {
    if (c > 0) return torch::eye(3, torch::kDouble);
    // Half turn about any axis perpendicular to a.
    auto p = torch::cross(a, std::abs(a[0].item<double>()) < 0.9 ? torch::tensor({1.0, 0.0, 0.0}, torch::kDouble)
                                                               : torch::tensor({0.0, 1.0, 0.0}, torch::kDouble), 0);
    return axis_angle_to_matrix(unit(p) * M_PI);
  }
  return axis_angle_to_matrix(axis / s * std::atan2(s, c));
}

}  // namespace

bool is_cmu_skeleton(const BvhMotion& bvh) {
  for (const auto& m : kCmuMap) {
    if (bvh.index(m.bvh) < 0) return false;
    for (const Direction* d : {&m.d1, &m.d2}) {
      if (d->weight == 0 || d->from[0] == '\0') continue;
      std::string to = d->to;
      if (to.size() > 4 && to.substr(to.size() - 4) == ":end") to = to.substr(0, to.size() - 4);
      if (bvh.index(d->from) < 0 || bvh.index(to) < 0) return false;
    }
  }
  return true;
}

RetargetedMotion retarget_bvh(const BvhMotion& bvh, const BodyModel& body, const RetargetOptions& opt,
                              const std::string& what) {
  SF_THROW_IF(body.num_joints() != 52, "{}: retargeting needs an SMPL+H-layout body (52 joints), '{}' has {}",
              what, body.name, body.num_joints());
  SF_THROW_IF(!is_cmu_skeleton(bvh),
              "{}: not a CMU 31-joint skeleton (joints Hips, LeftUpLeg, ..., LeftHandIndex1 expected); only the CMU "
              "skeleton is mapped",
              what);
  SF_THROW_IF(opt.step < 1 || opt.first < 0, "{}: retarget step must be >= 1 and first >= 0", what);
  SF_THROW_IF(bvh.num_frames <= opt.first, "{}: 'Frames:' is {}, expected more than {} frame(s) of motion", what,
              bvh.num_frames, opt.first);
  const double scale = opt.scale > 0 ? opt.scale : kCmuUnitsToMetres;
  const auto& parents = body.parents;

  // Rest directions of both skeletons.
  auto rest = rest_joints(body, torch::zeros({1, body.num_betas()}, body.v_template.options()))
                  .squeeze(0).to(torch::kDouble).cpu();  // [52, 3]
  auto bvh_rest = bvh_rest_positions(bvh), bvh_end = bvh_rest_end_positions(bvh);
  auto bvh_point = [&](const std::string& name) {
    if (name.size() > 4 && name.substr(name.size() - 4) == ":end") return bvh_end[bvh.index(name.substr(0, name.size() - 4))];
    return bvh_rest[bvh.index(name)];
  };
  auto axis_vec = [](const std::string& a) {
    auto v = torch::zeros({3}, torch::kDouble);
    v[a[1] - 'x'] = a[0] == '-' ? -1.0 : 1.0;
    return v;
  };

  std::vector<at::Tensor> align(22);
  std::vector<int64_t> source(22);
  for (const auto& m : kCmuMap) {
    source[m.smpl] = bvh.index(m.bvh);
    std::vector<std::pair<at::Tensor, at::Tensor>> pairs;
    std::vector<double> w;
    for (const Direction* d : {&m.d1, &m.d2}) {
      if (d->weight == 0) continue;
      at::Tensor s, b;
      if (d->a < 0) {
        s = b = axis_vec(d->to);
      } else {
        s = unit(rest[d->b] - rest[d->a]);
        b = unit(bvh_point(d->to) - bvh_point(d->from));
      }
      pairs.emplace_back(s, b);
      w.push_back(d->weight);
    }
    if (pairs.size() == 1) {
      align[m.smpl] = minimal_rotation(pairs[0].first, pairs[0].second);
    } else {  // weighted Kabsch: R = argmax tr(R^T H), H = sum w b a^T
      auto H = torch::zeros({3, 3}, torch::kDouble);
      for (size_t i = 0; i < pairs.size(); ++i) H += w[i] * torch::outer(pairs[i].second, pairs[i].first);
      align[m.smpl] = svd_orthogonalize(H);
    }
  }

  // Frames to keep.
  const int64_t first = std::min(opt.first, bvh.num_frames);
  auto pose = bvh_forward(bvh, first);
  auto keep = torch::arange(0, pose.global_rotations.size(0), opt.step, torch::kLong);
  auto G_bvh = pose.global_rotations.index_select(0, keep);  // [F, N, 3, 3]
  const int64_t F = G_bvh.size(0);
  auto src = torch::tensor(source, torch::kLong);
  auto A = torch::stack(align);                                               // [22, 3, 3]
  auto G = torch::matmul(G_bvh.index_select(1, src), A.unsqueeze(0));        // [F, 22, 3, 3] SMPL world rotations
  auto local = torch::eye(3, torch::kDouble).expand({F, 52, 3, 3}).clone();
  local.select(1, 0).copy_(G.select(1, 0));
  for (int64_t j = 1; j < 22; ++j)
    local.select(1, j).copy_(torch::matmul(G.select(1, parents[j]).transpose(-1, -2), G.select(1, j)));
  // Re-orthonormalise (float drift of long chains).
  local.slice(1, 0, 22).copy_(svd_orthogonalize(local.slice(1, 0, 22)));

  RetargetedMotion out;
  out.rotations = local;
  auto root = pose.positions.index_select(0, keep).select(1, 0) * scale;  // [F, 3]
  out.trans = root - rest[0];
  out.fps = bvh.fps() / static_cast<double>(opt.step);
  return out;
}

}  // namespace skelformer
