#include "skelformer/io/motion_io.h"

#include <torch/torch.h>

#include <algorithm>
#include <cstring>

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

namespace {
// check_shape's NaN/Inf test, a block of frames at a time: at::isfinite over a whole [F, 156] float64 array makes
// temporaries as large as the array (12 MB at 10,000 frames), in write_amass_npz too, which otherwise streams.
void check_finite_frames(const at::Tensor& t, const char* name, const std::string& what) {
  if (!t.is_floating_point() || t.numel() == 0) return;
  const int64_t F = t.size(0), step = 1024;
  for (int64_t s = 0; s < F; s += step)
    SF_THROW_IF(!torch::isfinite(t.slice(0, s, std::min(F, s + step))).all().item<bool>(), "{}: {} contains NaN or Inf",
                what, name);
}
}  // namespace

void MotionSequence::validate(const std::string& what) const {
  SF_THROW_IF(!poses.defined(), "{}: no poses", what);
  check_shape(poses, {"F", 156}, "poses", what);
  check_finite_frames(poses, "poses", what);
  const int64_t F = poses.size(0);
  if (poses_as_stored.defined()) {
    check_shape(poses_as_stored, {Dim("F", F), "3J"}, "poses", what);
    check_finite_frames(poses_as_stored, "poses", what);
  }
  SF_THROW_IF(!trans.defined(), "{}: no trans", what);
  check_shape(trans, {Dim("F", F), 3}, "trans", what);
  check_finite_frames(trans, "trans", what);
  SF_THROW_IF(!betas.defined(), "{}: no betas", what);
  check_shape(betas, {"S"}, "betas", what, true);
  if (betas_per_frame.defined()) {
    check_shape(betas_per_frame, {Dim("F", F), Dim("S", betas.size(0))}, "betas_per_frame", what);
    check_finite_frames(betas_per_frame, "betas_per_frame", what);
  }
  if (joints.defined()) {
    check_shape(joints, {Dim("F", F), "J", 3}, "joints", what);
    check_finite_frames(joints, "joints", what);
  }
  if (vertices.defined()) {
    check_shape(vertices, {Dim("F", F), "V", 3}, "vertices", what);
    check_finite_frames(vertices, "vertices", what);
  }
  if (keypoint_error.defined()) {
    check_shape(keypoint_error, {Dim("F", F)}, "keypoint_error", what, false);
    SF_THROW_IF(!torch::isnan(keypoint_error).logical_or(torch::isfinite(keypoint_error).logical_and(keypoint_error >= 0))
                     .all().item<bool>(),
                "{}: keypoint_error must be >= 0 or NaN (a frame with no visible keypoint)", what);
  }
  SF_THROW_IF(!(fps >= 0), "{}: mocap_framerate must be >= 0, got {}", what, fps);
}

MotionSequence read_amass_npz(const std::string& path) {
  Npz npz = read_npz(path);
  // Each file array is freed once it is a tensor: a long motion's arrays are not held twice (docs/memory.md).
  auto take = [&](const char* key, at::ScalarType dtype) {
    NpyArray& a = npz.at(key);
    at::Tensor t = npy_to_tensor(a, path + ":" + key, dtype);
    std::vector<uint8_t>().swap(a.bytes);
    return t;
  };
  MotionSequence m;
  at::Tensor raw;
  if (npz.count("poses")) {
    raw = take("poses", torch::kDouble);
  } else {
    SF_THROW_IF(!npz.count("root_orient") || !npz.count("pose_body"),
                "{}: missing array 'poses' (AMASS [F, 156]; or root_orient + pose_body [+ pose_hand])", path);
    auto root = take("root_orient", torch::kDouble);
    auto body = take("pose_body", torch::kDouble);
    check_shape(root, {"F", 3}, "root_orient", path);
    check_shape(body, {Dim("F", root.size(0)), 63}, "pose_body", path);
    auto hand = torch::zeros({root.size(0), 90}, torch::kDouble);
    m.has_finger_poses = npz.count("pose_hand") > 0;
    if (npz.count("pose_hand")) {
      hand = take("pose_hand", torch::kDouble);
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
    m.trans = take("trans", torch::kDouble);
    check_shape(m.trans, {Dim("F", F), 3}, "trans", path);
  } else {
    m.trans = torch::zeros({F, 3}, torch::kDouble);
  }
  if (npz.count("betas")) {
    auto b = take("betas", torch::kDouble);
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
    m.betas_per_frame = take("betas_per_frame", torch::kDouble);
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
  if (npz.count("joints")) m.joints = take("joints", torch::kFloat);
  if (npz.count("vertices")) m.vertices = take("vertices", torch::kFloat);
  if (npz.count("keypoint_error"))
    m.keypoint_error = take("keypoint_error", torch::kFloat);
  m.validate(path);
  return m;
}

namespace {
// Registers `t` as member `key` of dtype `dtype` (float32 or float64): its rows are converted (and copied off a
// GPU) a chunk at a time while the file is written, so no converted copy of the whole tensor is ever made. A
// slice (a non-contiguous view) is made contiguous a chunk at a time too.
void add_tensor(NpzWriter& w, const std::string& key, const at::Tensor& t, at::ScalarType dtype) {
  SF_CHECK(dtype == at::kFloat || dtype == at::kDouble);
  const at::Tensor src = t.dim() == 0 ? t.detach().reshape({1}) : t.detach();
  w.add_rows(key, dtype == at::kDouble ? DType::kFloat64 : DType::kFloat32, dtype == at::kDouble ? 8 : 4,
             std::vector<int64_t>(t.sizes().begin(), t.sizes().end()),
             [src, dtype](int64_t first, int64_t count, uint8_t* out) {
               const at::Tensor rows = src.slice(0, first, first + count).to(at::kCPU, dtype).contiguous();
               std::memcpy(out, rows.data_ptr(), rows.nbytes());
             });
}
}  // namespace

void write_amass_npz(const std::string& path, const MotionSequence& m, Npz extra) {
  m.validate(path);
  static const char* const kOwn[] = {"poses", "root_orient", "pose_body", "trans", "betas", "mocap_framerate",
                                     "gender", "betas_per_frame", "joints", "vertices", "keypoint_error"};
  for (const auto& [key, a] : extra)
    for (const char* own : kOwn)
      SF_THROW_IF(key == own, "{}: extra array '{}' is one of the motion's own", path, key);
  NpzWriter npz(path);
  for (auto& [key, a] : extra) npz.add(key, std::move(a));
  if (m.has_finger_poses) {
    add_tensor(npz, "poses", m.poses, torch::kDouble);
  } else {
    // No finger capture: the split layout without pose_hand, which reads back with has_finger_poses = false.
    add_tensor(npz, "root_orient", m.poses.slice(1, 0, 3), torch::kDouble);
    add_tensor(npz, "pose_body", m.poses.slice(1, 3, 66), torch::kDouble);
  }
  add_tensor(npz, "trans", m.trans, torch::kDouble);
  if (m.betas.numel() > 0) add_tensor(npz, "betas", m.betas, torch::kDouble);
  npz.add("mocap_framerate", NpyArray::scalar_double(m.fps));
  npz.add("gender", NpyArray::scalar_string(m.gender));
  if (m.betas_per_frame.defined()) add_tensor(npz, "betas_per_frame", m.betas_per_frame, torch::kFloat);
  if (m.joints.defined()) add_tensor(npz, "joints", m.joints, torch::kFloat);
  if (m.vertices.defined()) add_tensor(npz, "vertices", m.vertices, torch::kFloat);
  if (m.keypoint_error.defined()) add_tensor(npz, "keypoint_error", m.keypoint_error, torch::kFloat);
  npz.commit();
}

}  // namespace skelformer
