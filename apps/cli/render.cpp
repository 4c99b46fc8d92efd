// skelformer render body: the body mesh at rest and/or at frames of an AMASS npz, side by side, as one PNG; or,
// with --calib, each frame as every calibrated camera sees it (studio look, synth/studio.h), one PNG each.
#include <torch/torch.h>

#include <filesystem>
#include <sstream>

#include "command.h"
#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/io/calibration_io.h"
#include "skelformer/io/motion_io.h"
#include "skelformer/render/mesh_render.h"
#include "skelformer/synth/studio.h"
#include "skelformer/body/demo_poses.h"

namespace skelformer::cli {
namespace {

std::vector<int64_t> parse_frames(const std::string& s) {
  std::vector<int64_t> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    SF_THROW_IF(item.empty(), "--frames '{}': expected comma-separated frame numbers, e.g. 0,10,20", s);
    size_t used = 0;
    int64_t v = -1;
    try {
      v = std::stoll(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    SF_THROW_IF(used != item.size() || v < 0, "--frames '{}': '{}' is not a frame number (>= 0)", s, item);
    out.push_back(v);
  }
  SF_THROW_IF(out.empty(), "--frames is empty: expected comma-separated frame numbers, e.g. 0,10,20");
  return out;
}

// Posed vertices [P, V, 3] for poses [P, 3J'], betas [S'] / [P, S'] or undefined, trans [P, 3] or undefined.
at::Tensor pose_vertices(const BodyModel& m, const at::Tensor& poses, const at::Tensor& betas, const at::Tensor& trans) {
  torch::NoGradGuard ng;
  return forward_axis_angle(m, poses.to(torch::kFloat), betas.defined() ? betas.to(torch::kFloat) : betas,
                            trans.defined() ? trans.to(torch::kFloat) : trans)
      .vertices;
}

int run_render(const std::vector<std::string>& args) {
  CLI::App app{"Render a body mesh to PNG: the rest pose and/or frames of an AMASS-layout pose file, side by side",
               "skelformer render"};
  std::string subject, model, poses_path, frames_str = "0", out, calibration;
  uint64_t seed = 1;
  bool rest = false, demo = false;
  RenderOptions opt;
  app.add_option("subject", subject, "What to render: body")->required();
  app.add_option("--model", model, "Body model: default, or an SMPL/SMPL+H/SMPL-X .npz")->capture_default_str();
  app.add_option("--poses", poses_path, "AMASS-layout .npz (poses [F, 72|156|165], optional betas, trans)");
  app.add_option("--frames", frames_str, "Frames of --poses to render, comma-separated")->capture_default_str();
  app.add_flag("--rest", rest, "Also render the rest pose (first panel); the default when --poses is not given");
  app.add_flag("--demo", demo, "Render the built-in demo poses (rest, walk, reach) instead of --poses");
  app.add_option("--calib", calibration,
                 "Render through these cameras (TOML, JSON, OpenCV YAML/XML) at their resolution, with a floor and "
                 "person colours; --out is then a folder of <camera>_<frame>.png");
  app.add_option("--seed", seed, "With --calib: the person's colours")->capture_default_str();
  app.add_option("--out", out, "Output .png (a folder with --calib)")->required();
  app.add_option("--width", opt.width, "Width of each panel in pixels")->capture_default_str();
  app.add_option("--height", opt.height, "Height of each panel in pixels")->capture_default_str();
  if (int rc = parse_args(app, args); rc >= 0) return rc;

  SF_THROW_IF(subject != "body", "render: unknown subject '{}', expected 'body'", subject);
  SF_THROW_IF(demo && !poses_path.empty(), "render: give either --demo or --poses, not both");
  BodyModel m = load_body_model(model);
  std::vector<MeshView> panels;
  auto add_panels = [&](const at::Tensor& verts) {
    for (int64_t i = 0; i < verts.size(0); ++i) panels.push_back({verts[i], m.faces, {}});
  };
  const int64_t J = m.num_joints();
  if (rest || (poses_path.empty() && !demo)) add_panels(pose_vertices(m, torch::zeros({1, 3 * J}), {}, {}));
  if (demo) add_panels(pose_vertices(m, demo_poses(), {}, demo_trans()));
  if (!poses_path.empty()) {
    MotionSequence seq = read_amass_npz(poses_path);
    auto frames = parse_frames(frames_str);
    for (int64_t f : frames) {
      SF_THROW_IF(f >= seq.num_frames(), "{}: frame {} requested, the file has {} frames (0..{})", poses_path, f,
                  seq.num_frames(), seq.num_frames() - 1);
    }
    auto idx = torch::tensor(frames, torch::kLong);
    const auto& rows = seq.poses_as_stored.defined() ? seq.poses_as_stored : seq.poses;  // the file's family
    auto betas = seq.betas.unsqueeze(0).expand({idx.size(0), seq.betas.size(0)});
    add_panels(pose_vertices(m, rows.index_select(0, idx), betas, seq.trans.index_select(0, idx)));
  }
  if (!calibration.empty()) {
    SF_THROW_IF(panels.empty(), "render --calib: nothing to render");
    const auto cams = read_calibration(calibration);
    SF_THROW_IF(cams.empty(), "{}: no cameras", calibration);
    std::vector<at::Tensor> vs;
    for (const auto& p : panels) vs.push_back(p.vertices.to(torch::kFloat));
    auto verts = torch::stack(vs);  // [P, V, 3]
    // The floor under the lowest vertex along the calibration's up: the world axis the cameras' image-up
    // directions agree on most (-y of each camera in the world).
    Eigen::Vector3d up_sum = Eigen::Vector3d::Zero();
    for (const auto& c : cams) up_sum -= c.R.row(1).transpose();
    int axis = 0;
    up_sum.cwiseAbs().maxCoeff(&axis);
    SceneFrame scene;
    scene.up = Eigen::Vector3d::Unit(axis) * (up_sum[axis] >= 0 ? 1.0 : -1.0);
    auto upt = torch::tensor({scene.up.x(), scene.up.y(), scene.up.z()}, torch::kFloat);
    scene.floor = torch::matmul(verts, upt).min().item<double>();
    auto c = verts.reshape({-1, 3}).mean(0).to(torch::kDouble).contiguous();
    const double* pc = c.data_ptr<double>();
    const Eigen::Vector3d ctr(pc[0], pc[1], pc[2]);
    scene.center = ctr - (ctr.dot(scene.up) - scene.floor) * scene.up;
    double radius = 1e9;
    for (const auto& cam : cams) {
      const Eigen::Vector3d d = cam.center() - scene.center;
      radius = std::min(radius, (d - d.dot(scene.up) * scene.up).norm());
    }
    std::filesystem::create_directories(out);
    const auto colors = person_colors(m, seed);
    for (size_t i = 0; i < panels.size(); ++i)
      for (const auto& cam : cams) {
        auto r = render_studio_frame(verts[i], m.faces.to(torch::kLong), colors, cam, scene, 0.9 * radius);
        const std::string path = fmt::format("{}/{}_{:06d}.png", out, cam.name, i);
        write_png(r.image, path);
        log_info(fmt::format("render: wrote {} ({}x{})", path, r.image.width, r.image.height));
      }
    return 0;
  }
  Image img = render_panels(panels, opt);
  write_png(img, out);
  log_info(fmt::format("render: wrote {} ({}x{}, {} panel(s), {} vertices, {} faces)", out, img.width, img.height,
                       panels.size(), m.num_vertices(), m.num_faces()));
  return 0;
}

}  // namespace

SF_REGISTER_COMMAND("render", "Render the body mesh (rest pose and/or pose-file frames) side by side to a PNG",
                    run_render);

}  // namespace skelformer::cli
