// Writes the synthetic studio folder; see studio_writer.h.
#include "skelformer/synth/studio_writer.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/io/calibration_io.h"
#include "skelformer/io/keypoints2d_io.h"
#include "skelformer/io/keypoints3d_io.h"
#include "skelformer/keypoints/layout.h"
#include "skelformer/core/tensor_npy.h"

namespace fs = std::filesystem;

namespace skelformer {

MultiViewKeypoints2D project_keypoints(const std::vector<Camera>& cameras, const at::Tensor& keypoints,
                                       const std::string& layout, double fps) {
  check_shape(keypoints, {"F", "K", 3}, "keypoints", "project_keypoints", /*finite=*/true);
  const auto kp = keypoints.to(torch::kCPU, torch::kDouble).contiguous();
  const int64_t F = kp.size(0), K = kp.size(1), C = static_cast<int64_t>(cameras.size());
  MultiViewKeypoints2D out;
  out.layout = layout;
  out.fps = fps;
  for (const auto& c : cameras) out.camera_names.push_back(c.name);
  out.resize(C, F, 1, K);
  std::vector<double> px(static_cast<size_t>(2 * F * K));
  for (int64_t c = 0; c < C; ++c) {
    const Camera& cam = cameras[c];
    project_points(cam, kp.data_ptr<double>(), F * K, px.data(), true);
    for (int64_t f = 0; f < F; ++f) {
      bool any = false;
      for (int64_t k = 0; k < K; ++k) {
        const double x = px[2 * (f * K + k)], y = px[2 * (f * K + k) + 1];
        if (!std::isfinite(x) || !std::isfinite(y) || x < 0 || y < 0 || (cam.width > 0 && x >= cam.width) ||
            (cam.height > 0 && y >= cam.height))
          continue;
        float* p = out.at(c, f, 0, k);
        p[0] = static_cast<float>(x), p[1] = static_cast<float>(y), p[2] = 1.0f;
        any = true;
      }
      if (any) out.person_id(c, f, 0) = 0;
    }
  }
  return out;
}

StudioOutput write_studio(const BodyModel& body, const MotionSequence& motion, const StudioOptions& opt,
                          const std::string& dir) {
  opt.rig.validate();
  SF_THROW_IF(dir.empty(), "synth: no output folder given");
  SF_THROW_IF(fs::exists(dir), "synth: {} exists; remove it or choose another --out", dir);
  motion.validate("synth motion");
  const int64_t F = motion.num_frames();
  SF_THROW_IF(F == 0, "synth: the motion has no frames");
  const std::string tmp = dir + ".partial";
  std::error_code ec;
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp, ec);
  SF_THROW_IF(!fs::is_directory(tmp), "synth: cannot create {} ({})", tmp, ec.message());

  torch::NoGradGuard ng;
  StudioOutput out;
  out.frames = F;
  const at::Tensor betas = motion.betas.defined() && motion.betas.numel() > 0 ? motion.betas.to(torch::kDouble) : at::Tensor();
  const at::Tensor trans = motion.trans.defined() ? motion.trans.to(torch::kDouble) : torch::zeros({F, 3}, torch::kDouble);
  // Posed joints and vertices of the whole motion, in chunks.
  std::vector<at::Tensor> js, vs;
  for (int64_t s = 0; s < F; s += 128) {
    const int64_t e = std::min(F, s + 128);
    auto o = forward_axis_angle(body, motion.poses.slice(0, s, e).to(torch::kDouble), betas, trans.slice(0, s, e));
    js.push_back(o.joints.to(torch::kCPU, torch::kFloat));
    vs.push_back(o.vertices.to(torch::kCPU, torch::kFloat));
  }
  const at::Tensor joints = torch::cat(js), verts = torch::cat(vs);
  out.scene = scene_frame(joints, verts);
  out.cameras = ring_cameras(opt.rig, out.scene);
  write_calibration_toml((fs::path(tmp) / "calibration.toml").string(), out.cameras);
  out.files.push_back("calibration.toml");
  MotionSequence gt;
  gt.poses = motion.poses.to(torch::kDouble);
  gt.trans = trans;
  gt.betas = betas.defined() ? betas : torch::zeros({0}, torch::kDouble);
  gt.fps = motion.fps;
  gt.gender = motion.gender;
  write_amass_npz((fs::path(tmp) / "motion.npz").string(), gt);
  out.files.push_back("motion.npz");
  const auto known = layout_names();
  for (const auto& [layout, reg] : body.keypoint_regressors) {
    // Regressors kept under other names (e.g. wholebody65_anatomical beside a learned wholebody65) have no
    // registered layout for the keypoint files.
    if (std::find(known.begin(), known.end(), layout) == known.end()) continue;
    auto kp = regress_keypoints(body, layout, verts.to(body.v_template.device(), body.v_template.scalar_type()))
                  .to(torch::kCPU, torch::kFloat).contiguous();
    Keypoints3D k3;
    k3.layout = layout;
    k3.fps = motion.fps;
    k3.frames = F;
    k3.num_keypoints = kp.size(1);
    k3.keypoints.assign(kp.data_ptr<float>(), kp.data_ptr<float>() + kp.numel());
    k3.confidence.assign(static_cast<size_t>(F * kp.size(1)), 1.0f);
    write_keypoints3d_npz((fs::path(tmp) / ("keypoints3d_" + layout + ".npz")).string(), k3);
    write_keypoints2d_npz((fs::path(tmp) / ("keypoints2d_" + layout + ".npz")).string(),
                          project_keypoints(out.cameras, kp, layout, motion.fps));
    out.files.push_back("keypoints3d_" + layout + ".npz");
    out.files.push_back("keypoints2d_" + layout + ".npz");
  }
  if (opt.images) {
    const at::Tensor colors = person_colors(body, opt.seed);
    const at::Tensor faces = body.faces.to(torch::kCPU, torch::kLong).contiguous();
    const double floor_radius = 0.9 * opt.rig.distance;
    for (const auto& c : out.cameras) fs::create_directories(fs::path(tmp) / c.name);
    Progress bar("synth", F * static_cast<int64_t>(out.cameras.size()), "images");
    double render_s = 0;
    for (int64_t f = 0; f < F; ++f) {
      for (const auto& c : out.cameras) {
        const auto t0 = std::chrono::steady_clock::now();
        auto r = render_studio_frame(verts[f], faces, colors, c, out.scene, floor_radius);
        render_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        char name[32];
        std::snprintf(name, sizeof name, "%06lld.png", static_cast<long long>(f));
        write_png(r.image, (fs::path(tmp) / c.name / name).string());
        bar.advance();
      }
    }
    bar.finish();
    out.render_ms_per_image = 1000.0 * render_s / static_cast<double>(F * out.cameras.size());
  }
  fs::rename(tmp, dir, ec);
  SF_THROW_IF(ec, "synth: cannot rename {} to {} ({})", tmp, dir, ec.message());
  return out;
}

}  // namespace skelformer
