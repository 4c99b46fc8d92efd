// `skelformer synth`: a motion rendered by a ring of calibrated cameras, with its ground truth (synth/studio_writer.h).
#include <torch/torch.h>

#include <cstdio>
#include <filesystem>

#include "command.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/io/motion_io.h"
#include "skelformer/synth/studio.h"
#include "skelformer/synth/studio_writer.h"

namespace skelformer::cli {
namespace {

// "1280x720" -> (1280, 720); throws Error otherwise.
std::pair<int, int> parse_resolution(const std::string& s) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  SF_THROW_IF(std::sscanf(s.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X'),
              "--resolution '{}': expected WIDTHxHEIGHT, e.g. 1280x720", s);
  return {w, h};
}

int run_synth(const std::vector<std::string>& args) {
  CLI::App app{"Renders a motion through a ring of calibrated cameras (a synthetic studio) and writes per-camera\n"
               "image folders, calibration.toml, the motion (AMASS npz) and its 3D and 2D keypoints per layout.",
               "skelformer synth"};
  std::string motion_arg, out, model, resolution = "1280x720";
  StudioOptions so;
  int64_t frames = 0, every = 1;
  double fps = 30.0;
  bool no_images = false;
  app.add_option("--motion", motion_arg,
                 "a built-in motion (idle, walk, squat, wave) or an AMASS-layout npz (BVH: convert it first with "
                 "`skelformer data bvh2amass`)")
      ->required();
  app.add_option("--cameras", so.rig.cameras, "cameras on the ring")->capture_default_str();
  app.add_option("--out", out, "output folder (must not exist)")->required();
  app.add_option("--body", model, "body model: 'default' or an SMPL+H-layout npz")->capture_default_str();
  app.add_option("--frames", frames, "frames: a built-in motion's length (default 60), or at most this many of a file "
                 "(0 = all)")->check(CLI::NonNegativeNumber);
  app.add_option("--every", every, "keep every N-th frame of a file")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--fps", fps, "frame rate of a built-in motion")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--distance", so.rig.distance, "ring radius (m)")->capture_default_str();
  app.add_option("--camera-height", so.rig.height, "camera height above the floor (m)")->capture_default_str();
  app.add_option("--aim-height", so.rig.aim_height, "height the cameras look at (m)")->capture_default_str();
  app.add_option("--start-deg", so.rig.start_deg, "azimuth of the first camera (deg)")->capture_default_str();
  app.add_option("--resolution", resolution, "image size WIDTHxHEIGHT")->capture_default_str();
  app.add_option("--fov", so.rig.fov_y_deg, "vertical field of view (deg)")->capture_default_str();
  app.add_option("--seed", so.seed, "the person's colours")->capture_default_str();
  app.add_flag("--no-images", no_images, "write the calibration and ground truth only");
  if (int rc = parse_args(app, args); rc >= 0) return rc;

  std::tie(so.rig.width, so.rig.height_px) = parse_resolution(resolution);
  so.rig.validate();
  so.images = !no_images;
  SF_THROW_IF(std::filesystem::exists(out), "synth: {} exists; remove it or choose another --out", out);
  BodyModel body = load_body_model(model);
  SF_THROW_IF(body.num_joints() != 52, "synth: the body model has {} joints; synth poses SMPL+H (52)", body.num_joints());
  MotionSequence motion;
  const auto names = procedural_motion_names();
  if (std::find(names.begin(), names.end(), motion_arg) != names.end()) {
    motion = procedural_motion(motion_arg, frames > 0 ? frames : 60, fps);
  } else {
    SF_THROW_IF(!std::filesystem::exists(motion_arg),
                "synth --motion {}: neither a built-in motion (idle, walk, squat, wave) nor an existing file", motion_arg);
    motion = read_amass_npz(motion_arg);
    const int64_t F = motion.num_frames();
    auto idx = torch::arange(0, F, every, torch::kLong);
    if (frames > 0 && idx.numel() > frames) idx = idx.slice(0, 0, frames);
    motion.poses = motion.poses.index_select(0, idx);
    motion.trans = motion.trans.index_select(0, idx);
    motion.poses_as_stored = at::Tensor();
    motion.fps = motion.fps > 0 ? motion.fps / every : 0.0;
  }
  log_info(fmt::format("synth: {} frames of '{}', {} cameras at {} m, {}x{}", motion.num_frames(), motion_arg,
                       so.rig.cameras, so.rig.distance, so.rig.width, so.rig.height_px));
  auto r = write_studio(body, motion, so, out);
  log_info(fmt::format("synth: wrote {} ({} frames x {} cameras{}; up axis ({:.0f}, {:.0f}, {:.0f}), floor at {:.3f} m)",
                       out, r.frames, r.cameras.size(),
                       so.images ? fmt::format(", rendering {:.0f} ms per image", r.render_ms_per_image) : "",
                       r.scene.up.x(), r.scene.up.y(), r.scene.up.z(), r.scene.floor));
  return 0;
}

}  // namespace

SF_REGISTER_COMMAND("synth", "synthetic studio: a motion rendered by a ring of calibrated cameras, with ground truth",
                    run_synth);

}  // namespace skelformer::cli
