// skelformer export: an IK results / AMASS npz to files that animation tools open (BVH, glb, OBJ per frame).
#include <torch/torch.h>

#include "command.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/io/export_frame.h"
#include "skelformer/io/motion_bvh.h"
#include "skelformer/io/motion_gltf.h"
#include "skelformer/io/motion_io.h"
#include "skelformer/io/motion_keypoints.h"
#include "skelformer/io/motion_obj.h"
#include "skelformer/io/trc_io.h"
#include "skelformer/keypoints/layout.h"

namespace skelformer::cli {
namespace {

int run_export(const std::vector<std::string>& args) {
  CLI::App app{"Export an IK results / AMASS npz (e.g. from `skelformer solve`) for animation tools, +Y up "
               "(docs/formats.md)"};
  std::string result, out, format = "bvh", body_name = "default", units = "cm", up = "auto";
  bool floor = true;
  app.add_option("--result", result, "IK results or AMASS npz (poses, betas, trans, mocap_framerate)")->required();
  app.add_option("--format", format,
                 "bvh: one file; glb: skinned, animated glTF binary; trc: the body's keypoints as OpenSim markers "
                 "(Pose2Sim names); obj: one mesh per frame")
      ->check(CLI::IsMember({"bvh", "glb", "trc", "obj"}))
      ->capture_default_str();
  app.add_option("--out", out, "output file (bvh, glb, trc) or folder (obj)")->required();
  std::string layout = "wholebody65";
  app.add_option("--layout", layout, "trc: the keypoint layout of the body's regressor to write")->capture_default_str();
  app.add_option("--body", body_name, "body model whose skeleton and shape space the poses use: 'default' or an npz")
      ->capture_default_str();
  app.add_option("--up", up,
                 "the motion's up direction, turned to +Y: auto (estimated from the pelvis -> neck direction, "
                 "snapped to an axis within 10 degrees) or +x, -x, +y, -y, +z, -z")
      ->check(CLI::IsMember({"auto", "+x", "-x", "+y", "-y", "+z", "-z", "x", "y", "z"}))
      ->capture_default_str();
  app.add_flag("--floor,!--no-floor", floor, "put the lowest foot joint over the sequence at y = 0 (default on)");
  app.add_option("--bvh-units", units, "BVH length unit")->check(CLI::IsMember({"cm", "m"}))->capture_default_str();
  if (int rc = parse_args(app, args); rc >= 0) return rc;

  auto motion = read_amass_npz(result);
  SF_THROW_IF(!(motion.fps > 0) && format != "obj",
              "{}: mocap_framerate is {}; a {} needs the frame rate (expected > 0)", result, motion.fps, format);
  auto body = load_body_model(body_name);
  ExportFrameOptions fo;
  fo.up = up;
  fo.floor = floor;
  const auto frame = export_frame_for_motion(motion, body, fo);
  log_info("export frame: " + frame.describe());
  const auto exported = to_export_frame(motion, body, frame);
  if (format == "bvh") {
    BvhExportOptions o;
    o.units_per_metre = units == "cm" ? 100.0 : 1.0;
    auto bvh = motion_to_bvh(exported, body, o);
    write_bvh(out, bvh);
    log_info(fmt::format("export: wrote {} ({} joints, {} frames at {:g} fps, {}, +Y up; joint rotations Z-Y-X "
                         "intrinsic)", out, bvh.joints.size(), bvh.num_frames, motion.fps, units));
  } else if (format == "glb") {
    write_glb(out, motion_to_skinned_animation(exported, body));
    log_info(fmt::format("export: wrote {} ({} joints, {} vertices, {} frames at {:g} fps, metres, +Y up; plain "
                         "LBS, no pose blend shapes)", out, body.num_joints(), body.num_vertices(),
                         exported.num_frames(), motion.fps));
  } else if (format == "trc") {
    auto k = motion_keypoints(exported, body, layout);
    TrcWriteOptions o;
    o.axes = TrcAxes::kYUp;  // the export frame is already OpenSim's Y up
    o.pose2sim_names = true;
    write_trc(out, k, get_layout(layout).names, o);
    log_info(fmt::format("export: wrote {} ({} markers of '{}', {} frames at {:g} fps, metres, +Y up)", out,
                         k.num_keypoints, layout, k.frames, motion.fps));
  } else {
    auto paths = write_obj_sequence(out, exported, body);
    log_info(fmt::format("export: wrote {} OBJ files to {} ({} .. {}; metres, +Y up)", paths.size(), out,
                         paths.front(), paths.back()));
  }
  return 0;
}

}  // namespace
SF_REGISTER_COMMAND("export", "IK results npz -> BVH, glb, TRC or OBJ sequence for animation tools", run_export);
}  // namespace skelformer::cli
