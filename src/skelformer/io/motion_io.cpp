#include "skelformer/io/motion_io.h"

#include <torch/torch.h>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/core/npy.h"
#include "skelformer/core/tensor_npy.h"

namespace skelformer {

at::Tensor poses_to_smplh(const at::Tensor& poses, const std::string& what) {
  SF_THROW_IF(poses.dim() != 2, "{}: poses must be [F, 72 | 156 | 165], got {}", what, shape_string(poses.sizes()));
  const int64_t W = poses.size(1);
  SF_THROW_IF(W != 72 && W != 156 && W != 165,
              "{}: poses has {} values per frame; expected 156 (SMPL+H), 72 (SMPL) or 165 (SMPL-X)", what, W);
  // SMPL's hand joints 22/23 and SMPL-X's jaw/eyes have no SMPL+H counterpart; missing fingers are at rest.
  return convert_poses(poses.to(torch::kDouble), pose_family_of_width(W), BodyFamily::kSMPLH).contiguous();
}

void MotionSequence::validate(const std::string& what) const {
  SF_THROW_IF(!poses.defined(), "{}: no poses", what);
  check_shape(poses, {"F", 156}, "poses", what, true);
  const int64_t F = poses.size(0);
  if (poses_as_stored.defined()) check_shape(poses_as_stored, {Dim("F", F), "3J"}, "poses", what, true);
  SF_THROW_IF(!trans.defined(), "{}: no trans", what);
  check_shape(trans, {Dim("F", F), 3}, "trans", what, true);
  SF_THROW_IF(!betas.defined(), "{}: no betas", what);
  check_shape(betas, {"S"}, "betas", what, true);
  if (betas_per_frame.defined()) check_shape(betas_per_frame, {Dim("F", F), Dim("S", betas.size(0))}, "betas_per_frame", what, true);
  if (joints.defined()) check_shape(joints, {Dim("F", F), "J", 3}, "joints", what, true);
  if (vertices.defined()) check_shape(vertices, {Dim("F", F), "V", 3}, "vertices", what, true);
  if (keypoint_error.defined()) {
    check_shape(keypoint_error, {Dim("F", F)}, "keypoint_error", what, false);
    SF_THROW_IF(!torch::isnan(keypoint_error).logical_or(torch::isfinite(keypoint_error).logical_and(keypoint_error >= 0))
                     .all().item<bool>(),
                "{}: keypoint_error must be >= 0 or NaN (a frame with no visible keypoint)", what);
  }
  SF_THROW_IF(!(fps >= 0), "{}: mocap_framerate must be >= 0, got {}", what, fps);
}

MotionSequence read_amass_npz(const std::string& path) {
  const Npz npz = read_npz(path);
  MotionSequence m;
  at::Tensor raw;
  if (npz.count("poses")) {
    raw = npy_to_tensor(npz.at("poses"), path + ":poses", torch::kDouble);
  } else {
    SF_THROW_IF(!npz.count("root_orient") || !npz.count("pose_body"),
                "{}: missing array 'poses' (AMASS [F, 156]; or root_orient + pose_body [+ pose_hand])", path);
    auto root = npy_to_tensor(npz.at("root_orient"), path + ":root_orient", torch::kDouble);
    auto body = npy_to_tensor(npz.at("pose_body"), path + ":pose_body", torch::kDouble);
    check_shape(root, {"F", 3}, "root_orient", path);
    check_shape(body, {Dim("F", root.size(0)), 63}, "pose_body", path);
    auto hand = torch::zeros({root.size(0), 90}, torch::kDouble);
    m.has_finger_poses = npz.count("pose_hand") > 0;
    if (npz.count("pose_hand")) {
      hand = npy_to_tensor(npz.at("pose_hand"), path + ":pose_hand", torch::kDouble);
      check_shape(hand, {Dim("F", root.size(0)), 90}, "pose_hand", path);
    }
    raw = torch::cat({root, body, hand}, 1);
  }
  SF_THROW_IF(raw.dim() != 2, "{}: poses must be [F, 156], got {}", path, shape_string(raw.sizes()));
  m.source_layout = raw.size(1) == 72 ? "smpl" : raw.size(1) == 165 ? "smplx" : "smplh";
  if (m.source_layout == "smpl") m.has_finger_poses = false;
  m.poses = poses_to_smplh(raw, path + ":poses");
  m.poses_as_stored = raw.to(torch::kDouble);
  const int64_t F = m.poses.size(0);
  SF_THROW_IF(F < 1, "{}: 'poses' has shape {}: 0 frames, expected at least one frame", path,
              shape_string(raw.sizes()));
  if (npz.count("trans")) {
    m.trans = npy_to_tensor(npz.at("trans"), path + ":trans", torch::kDouble);
    check_shape(m.trans, {Dim("F", F), 3}, "trans", path);
  } else {
    m.trans = torch::zeros({F, 3}, torch::kDouble);
  }
  if (npz.count("betas")) {
    auto b = npy_to_tensor(npz.at("betas"), path + ":betas", torch::kDouble);
    if (b.dim() == 2 && b.size(0) == 1 && F != 1) b = b.squeeze(0);
    SF_THROW_IF(b.dim() != 1 && !(b.dim() == 2 && b.size(0) == F),
                "{}: betas must be [S], [1, S] or [F={}, S], got {}", path, F, shape_string(b.sizes()));
    if (b.dim() == 2) {
      m.betas_per_frame = b;
      m.betas = b.mean(0);
    } else {
      m.betas = b;
    }
  } else {
    m.betas = torch::zeros({0}, torch::kDouble);  // none stored: a body pads them to its own S
  }
  if (npz.count("betas_per_frame")) {
    m.betas_per_frame = npy_to_tensor(npz.at("betas_per_frame"), path + ":betas_per_frame", torch::kDouble);
  }
  for (const char* key : {"mocap_framerate", "mocap_frame_rate"}) {
    if (!npz.count(key)) continue;
    auto v = npz.at(key).to_doubles();
    SF_THROW_IF(v.size() != 1, "{}: {} must be a scalar", path, key);
    m.fps = v[0];
    break;
  }
  if (npz.count("fit_loss")) {
    auto v = npz.at("fit_loss").to_doubles();
    SF_THROW_IF(v.size() != 1, "{}: fit_loss must be a scalar", path);
    m.fit_loss = v[0];
  }
  if (npz.count("gender")) {
    const auto& g = npz.at("gender");
    if (g.is_string()) {
      auto s = g.to_strings();
      SF_THROW_IF(s.size() != 1, "{}: gender must be a single string", path);
      m.gender = s[0];
    }
  }
  if (npz.count("joints")) m.joints = npy_to_tensor(npz.at("joints"), path + ":joints", torch::kFloat);
  if (npz.count("vertices")) m.vertices = npy_to_tensor(npz.at("vertices"), path + ":vertices", torch::kFloat);
  if (npz.count("keypoint_error"))
    m.keypoint_error = npy_to_tensor(npz.at("keypoint_error"), path + ":keypoint_error", torch::kFloat);
  m.validate(path);
  return m;
}

void write_amass_npz(const std::string& path, const MotionSequence& m) {
  m.validate(path);
  Npz npz;
  auto poses = m.poses.to(torch::kDouble).cpu().contiguous();
  if (m.has_finger_poses) {
    npz["poses"] = tensor_to_npy(poses);
  } else {
    // No finger capture: the split layout without pose_hand, which reads back with has_finger_poses = false.
    npz["root_orient"] = tensor_to_npy(poses.slice(1, 0, 3).contiguous());
    npz["pose_body"] = tensor_to_npy(poses.slice(1, 3, 66).contiguous());
  }
  npz["trans"] = tensor_to_npy(m.trans.to(torch::kDouble).cpu().contiguous());
  if (m.betas.numel() > 0) npz["betas"] = tensor_to_npy(m.betas.to(torch::kDouble).cpu().contiguous());
  npz["mocap_framerate"] = NpyArray::scalar_double(m.fps);
  npz["gender"] = NpyArray::scalar_string(m.gender);
  if (m.betas_per_frame.defined())
    npz["betas_per_frame"] = tensor_to_npy(m.betas_per_frame.to(torch::kFloat).cpu().contiguous());
  if (m.joints.defined()) npz["joints"] = tensor_to_npy(m.joints.to(torch::kFloat).cpu().contiguous());
  if (m.vertices.defined()) npz["vertices"] = tensor_to_npy(m.vertices.to(torch::kFloat).cpu().contiguous());
  if (m.keypoint_error.defined())
    npz["keypoint_error"] = tensor_to_npy(m.keypoint_error.to(torch::kFloat).cpu().contiguous());
  write_npz(path, npz);
}

}  // namespace skelformer
