// The synthetic studio: person colours, built-in motions, the scene frame, the camera ring and one studio image;
// see studio.h.
#include "skelformer/synth/studio.h"

#include <torch/torch.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <random>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/core/tensor_npy.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

using Rgb = std::array<float, 3>;

// SMPL+H joints (body.h order) by the clothing that covers them.
enum Cloth { kSkin, kShirt, kTrousers, kShoes };
Cloth cloth_of_joint(int64_t j) {
  switch (j) {
    case 0: case 1: case 2: case 4: case 5: return kTrousers;  // pelvis, hips, knees (thighs and shins)
    case 7: case 8: case 10: case 11: return kShoes;           // ankles, feet
    case 3: case 6: case 9: case 13: case 14: case 16: case 17: return kShirt;  // spine, collars, upper arms
    default: return kSkin;  // neck, head, forearms (short sleeves), hands
  }
}

// Rotation matrix [3, 3] (float64) about a world axis.
Eigen::Matrix3d axis_rotation(int axis, double angle) {
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
}

}  // namespace

at::Tensor person_colors(const BodyModel& body, uint64_t seed) {
  torch::NoGradGuard ng;
  std::mt19937_64 rng(seed);
  auto pick = [&](const std::vector<Rgb>& palette) { return palette[rng() % palette.size()]; };
  const std::vector<Rgb> skins = {{0.93f, 0.76f, 0.64f}, {0.80f, 0.60f, 0.46f}, {0.62f, 0.44f, 0.32f},
                                  {0.45f, 0.31f, 0.22f}, {0.96f, 0.82f, 0.72f}};
  const std::vector<Rgb> hairs = {{0.10f, 0.07f, 0.05f}, {0.30f, 0.19f, 0.10f}, {0.55f, 0.40f, 0.22f},
                                  {0.18f, 0.14f, 0.12f}};
  const std::vector<Rgb> shirts = {{0.80f, 0.15f, 0.15f}, {0.15f, 0.35f, 0.75f}, {0.20f, 0.60f, 0.30f},
                                   {0.90f, 0.75f, 0.20f}, {0.95f, 0.95f, 0.93f}, {0.45f, 0.20f, 0.55f}};
  const std::vector<Rgb> trousers = {{0.15f, 0.18f, 0.30f}, {0.25f, 0.25f, 0.25f}, {0.40f, 0.32f, 0.22f},
                                     {0.12f, 0.12f, 0.12f}};
  const std::vector<Rgb> shoes = {{0.08f, 0.08f, 0.08f}, {0.85f, 0.85f, 0.85f}, {0.35f, 0.20f, 0.12f}};
  const Rgb skin = pick(skins), hair = pick(hairs), shirt = pick(shirts), trouser = pick(trousers),
            shoe = pick(shoes);
  const Rgb eye = {0.08f, 0.06f, 0.05f}, brow = {hair[0] * 0.8f, hair[1] * 0.8f, hair[2] * 0.8f},
            lips = {skin[0] * 0.75f, skin[1] * 0.45f, skin[2] * 0.45f};

  const int64_t V = body.num_vertices();
  auto part = std::get<1>(body.weights.max(1)).to(torch::kCPU).contiguous();  // [V] joint of largest weight
  auto rest = shaped_vertices(body, torch::zeros({1, body.num_betas()}, body.v_template.options()))
                  .squeeze(0).to(torch::kCPU, torch::kDouble).contiguous();  // [V, 3] y-up, facing +z
  const int64_t* pj = part.data_ptr<int64_t>();
  const double* pv = rest.data_ptr<double>();
  // Face landmarks in the rest pose, when the body has the wholebody65 regressor.
  bool face = false;
  Eigen::Vector3d nose, eye_l, eye_r, ear_l, ear_r;
  if (body.keypoint_regressors.count("wholebody65")) {
    const auto& names = body.keypoint_regressors.at("wholebody65").names;
    auto kp = regress_keypoints(body, "wholebody65", rest.unsqueeze(0).to(body.v_template.options()))
                  .squeeze(0).to(torch::kCPU, torch::kDouble).contiguous();
    auto get = [&](const char* n, Eigen::Vector3d& out) {
      auto it = std::find(names.begin(), names.end(), n);
      if (it == names.end()) return false;
      const double* p = kp.data_ptr<double>() + 3 * (it - names.begin());
      out = Eigen::Vector3d(p[0], p[1], p[2]);
      return true;
    };
    face = get("nose", nose) && get("left_eye", eye_l) && get("right_eye", eye_r) && get("left_ear", ear_l) &&
           get("right_ear", ear_r);
  }
  auto colors = torch::empty({V, 3}, torch::kFloat);
  float* pc = colors.data_ptr<float>();
  for (int64_t v = 0; v < V; ++v) {
    Rgb c;
    switch (cloth_of_joint(pj[v])) {
      case kShirt: c = shirt; break;
      case kTrousers: c = trouser; break;
      case kShoes: c = shoe; break;
      default: c = skin;
    }
    if (face && (pj[v] == 15 || pj[v] == 12)) {
      const Eigen::Vector3d p(pv[3 * v], pv[3 * v + 1], pv[3 * v + 2]);
      const double eye_y = 0.5 * (eye_l.y() + eye_r.y()), ear_z = 0.5 * (ear_l.z() + ear_r.z());
      const bool front = p.z() > ear_z + 0.02;
      if (pj[v] == 15 && (p.y() > eye_y + 0.035 || (p.z() < ear_z - 0.005 && p.y() > nose.y() - 0.05))) {
        c = hair;  // the top and back of the head
      } else if (front) {
        for (const auto* e : {&eye_l, &eye_r}) {
          const double dx = p.x() - e->x(), dy = p.y() - e->y();
          if (dx * dx / (0.016 * 0.016) + dy * dy / (0.008 * 0.008) < 1.0 && p.z() > e->z() - 0.02) c = eye;
          if (std::abs(dx) < 0.02 && p.y() > e->y() + 0.013 && p.y() < e->y() + 0.021 && p.z() > e->z() - 0.02)
            c = brow;
        }
        const double mouth_y = nose.y() - 0.04;
        if (std::abs(p.x() - nose.x()) < 0.022 && std::abs(p.y() - mouth_y) < 0.006 && p.z() > nose.z() - 0.035)
          c = lips;
      }
    }
    pc[3 * v] = c[0], pc[3 * v + 1] = c[1], pc[3 * v + 2] = c[2];
  }
  return colors;
}

std::vector<std::string> procedural_motion_names() { return {"idle", "walk", "squat", "wave"}; }

MotionSequence procedural_motion(const std::string& name, int64_t frames, double fps) {
  const auto names = procedural_motion_names();
  SF_THROW_IF(std::find(names.begin(), names.end(), name) == names.end(),
              "synth: unknown built-in motion '{}' (expected idle, walk, squat or wave)", name);
  SF_THROW_IF(frames < 1 || !(fps > 0), "synth: a built-in motion needs frames >= 1 and fps > 0 (got {} and {})",
              frames, fps);
  constexpr int J = 52;
  std::vector<double> aa(static_cast<size_t>(frames) * J * 3, 0.0);
  auto set = [&](int64_t f, int j, const Eigen::Matrix3d& R) {
    const Eigen::AngleAxisd a(R);
    const Eigen::Vector3d v = a.axis() * a.angle();
    for (int k = 0; k < 3; ++k) aa[(f * J + j) * 3 + k] = v[k];
  };
  const double duration = frames / fps;
  for (int64_t f = 0; f < frames; ++f) {
    const double t = f / fps;
    // The root turns half a circle over the clip (about +y, the rest frame's up).
    set(f, 0, axis_rotation(1, M_PI * t / std::max(duration, 1e-9)));
    double arm_down = 1.25, l_arm_swing = 0, r_arm_swing = 0, elbow = 0.25;
    if (name == "idle") {
      const double s = std::sin(2 * M_PI * t / 3.0);
      set(f, 1, axis_rotation(2, 0.05 * s)), set(f, 2, axis_rotation(2, 0.05 * s));
      set(f, 3, axis_rotation(2, -0.04 * s));
      set(f, 15, axis_rotation(1, 0.25 * std::sin(2 * M_PI * t / 4.0)));
      arm_down = 1.2 + 0.05 * s;
    } else if (name == "walk") {
      const double ph = 2 * M_PI * t / 1.1;
      set(f, 1, axis_rotation(0, -0.45 * std::sin(ph)));
      set(f, 2, axis_rotation(0, 0.45 * std::sin(ph)));
      set(f, 4, axis_rotation(0, 0.55 * 0.5 * (1 + std::sin(ph + M_PI / 3))));
      set(f, 5, axis_rotation(0, 0.55 * 0.5 * (1 + std::sin(ph + M_PI + M_PI / 3))));
      set(f, 7, axis_rotation(0, -0.15 * std::sin(ph + 0.5))), set(f, 8, axis_rotation(0, 0.15 * std::sin(ph + 0.5)));
      set(f, 3, axis_rotation(1, 0.08 * std::sin(ph)));
      l_arm_swing = 0.35 * std::sin(ph), r_arm_swing = -0.35 * std::sin(ph);
    } else if (name == "squat") {
      const double d = 0.5 * (1 - std::cos(2 * M_PI * t / 2.5));
      set(f, 1, axis_rotation(0, -1.4 * d)), set(f, 2, axis_rotation(0, -1.4 * d));
      set(f, 4, axis_rotation(0, 2.1 * d)), set(f, 5, axis_rotation(0, 2.1 * d));
      set(f, 7, axis_rotation(0, -0.6 * d)), set(f, 8, axis_rotation(0, -0.6 * d));
      set(f, 3, axis_rotation(0, 0.3 * d));
      arm_down = 1.25 * (1 - d);
      l_arm_swing = r_arm_swing = -1.3 * d;  // arms forward
      elbow = 0.1;
    } else {  // wave
      set(f, 15, axis_rotation(1, -0.3));
      set(f, 17, axis_rotation(2, -0.9));  // the right arm raised sideways
      set(f, 19, axis_rotation(2, -1.0 - 0.45 * std::sin(2 * M_PI * t / 0.8)));  // the forearm waving
      set(f, 16, axis_rotation(0, 0.2 * std::sin(2 * M_PI * t / 1.6)) * axis_rotation(2, -arm_down));
      set(f, 18, axis_rotation(1, -elbow));
      continue;
    }
    // Arms: lowered from the T-pose about z, then swung about x (a negative angle swings a hanging arm forward).
    set(f, 16, axis_rotation(0, l_arm_swing) * axis_rotation(2, -arm_down));
    set(f, 17, axis_rotation(0, r_arm_swing) * axis_rotation(2, arm_down));
    set(f, 18, axis_rotation(1, -elbow)), set(f, 19, axis_rotation(1, elbow));
  }
  MotionSequence m;
  m.poses = torch::from_blob(aa.data(), {frames, J * 3}, torch::kDouble).clone();
  m.trans = torch::zeros({frames, 3}, torch::kDouble);
  m.betas = torch::zeros({0}, torch::kDouble);
  m.fps = fps;
  m.has_finger_poses = true;
  return m;
}

SceneFrame scene_frame(const at::Tensor& joints, const at::Tensor& vertices) {
  check_shape(joints, {"F", "J", 3}, "joints", "scene_frame", /*finite=*/true);
  check_shape(vertices, {joints.size(0), "V", 3}, "vertices", "scene_frame", /*finite=*/true);
  SF_THROW_IF(joints.size(0) == 0 || joints.size(1) < 13, "scene_frame: needs at least one frame of SMPL+H joints");
  torch::NoGradGuard ng;
  auto J = joints.to(torch::kCPU, torch::kDouble);
  auto d = (J.select(1, 12) - J.select(1, 0)).mean(0);  // pelvis -> neck
  auto a = d.abs().argmax().item<int64_t>();
  SceneFrame s;
  s.up = Eigen::Vector3d::Unit(static_cast<int>(a)) * (d[a].item<double>() >= 0 ? 1.0 : -1.0);
  auto up = torch::tensor({s.up.x(), s.up.y(), s.up.z()}, torch::kDouble);
  s.floor = torch::matmul(vertices.to(torch::kCPU, torch::kDouble), up).min().item<double>();
  auto root = J.select(1, 0).mean(0);
  const Eigen::Vector3d r(root[0].item<double>(), root[1].item<double>(), root[2].item<double>());
  s.center = r - (r.dot(s.up) - s.floor) * s.up;
  return s;
}

void StudioRig::validate() const {
  SF_THROW_IF(cameras < 1 || cameras > 64, "synth: --cameras {} (expected 1 to 64)", cameras);
  SF_THROW_IF(!(distance > 0.5), "synth: --distance {} m (expected > 0.5)", distance);
  SF_THROW_IF(!(height > 0) || !(aim_height >= 0), "synth: camera height {} and aim height {} (expected > 0, >= 0)",
              height, aim_height);
  SF_THROW_IF(width < 16 || height_px < 16 || width > 8192 || height_px > 8192,
              "synth: image size {}x{} (expected 16 to 8192 pixels each way)", width, height_px);
  SF_THROW_IF(!(fov_y_deg > 5 && fov_y_deg < 150), "synth: --fov {} deg (expected 5 to 150)", fov_y_deg);
}

std::vector<Camera> ring_cameras(const StudioRig& rig, const SceneFrame& scene) {
  rig.validate();
  const Eigen::Vector3d up = scene.up.normalized();
  // Horizontal axes: `forward` is the world axis after up in the cycle x -> y -> z (z for a y-up world, the
  // rest pose's facing direction), `side` completes the frame.
  int axis = 0;
  up.cwiseAbs().maxCoeff(&axis);
  const Eigen::Vector3d forward = Eigen::Vector3d::Unit((axis + 1) % 3);
  const Eigen::Vector3d side = up.cross(forward);
  const Eigen::Vector3d target = scene.center + rig.aim_height * up;
  const double f = 0.5 * rig.height_px / std::tan(0.5 * rig.fov_y_deg * M_PI / 180.0);
  std::vector<Camera> cams;
  for (int i = 0; i < rig.cameras; ++i) {
    const double az = (rig.start_deg + 360.0 * i / rig.cameras) * M_PI / 180.0;
    const Eigen::Vector3d eye = scene.center + rig.height * up + rig.distance * (std::cos(az) * forward + std::sin(az) * side);
    const Eigen::Vector3d z = (target - eye).normalized();
    const Eigen::Vector3d x = z.cross(up).normalized();
    const Eigen::Vector3d y = z.cross(x);
    Camera c;
    char name[16];
    std::snprintf(name, sizeof name, "cam%02d", i + 1);
    c.name = name;
    c.width = rig.width, c.height = rig.height_px;
    c.K << f, 0, 0.5 * rig.width, 0, f, 0.5 * rig.height_px, 0, 0, 1;
    c.R.row(0) = x.transpose(), c.R.row(1) = y.transpose(), c.R.row(2) = z.transpose();
    c.t = -c.R * eye;
    cams.push_back(c);
  }
  return cams;
}

RenderResult render_studio_frame(const at::Tensor& vertices, const at::Tensor& faces, const at::Tensor& colors,
                                 const Camera& cam, const SceneFrame& scene, double floor_radius) {
  FloorOptions fo;
  const Eigen::Vector3d fc = scene.center;
  fo.center = {fc.x(), fc.y(), fc.z()};
  fo.up = {scene.up.x(), scene.up.y(), scene.up.z()};
  fo.radius = floor_radius;
  fo.tile = std::min(0.5, floor_radius);
  MeshView body{vertices, faces, colors};
  return render_camera_view({floor_mesh(fo), body}, cam);
}

}  // namespace skelformer
