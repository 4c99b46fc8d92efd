// skelformer export: an IK results / AMASS npz to a file that animation tools open.
#include <torch/torch.h>

#include "command.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/io/motion_bvh.h"
#include "skelformer/io/motion_io.h"

namespace skelformer::cli {
namespace {

int run_export(const std::vector<std::string>& args) {
  CLI::App app{"Export an IK results / AMASS npz (e.g. from `skelformer solve`) for animation tools"};
  std::string result, out, format = "bvh", body_name = "default", units = "cm";
  app.add_option("--result", result, "IK results or AMASS npz (poses, betas, trans, mocap_framerate)")->required();
  app.add_option("--format", format, "output format")->check(CLI::IsMember({"bvh"}))->capture_default_str();
  app.add_option("--out", out, "output file")->required();
  app.add_option("--body", body_name, "body model whose skeleton and shape space the poses use: 'default' or an npz")
      ->capture_default_str();
  app.add_option("--bvh-units", units, "BVH length unit")->check(CLI::IsMember({"cm", "m"}))->capture_default_str();
  if (int rc = parse_args(app, args); rc >= 0) return rc;
  auto motion = read_amass_npz(result);
  SF_THROW_IF(!(motion.fps > 0), "{}: mocap_framerate is {}; a BVH needs the frame rate (expected > 0)", result,
              motion.fps);
  auto body = load_body_model(body_name);
  BvhExportOptions o;
  o.units_per_metre = units == "cm" ? 100.0 : 1.0;
  auto bvh = motion_to_bvh(motion, body, o);
  write_bvh(out, bvh);
  log_info(fmt::format("export: wrote {} ({} joints, {} frames at {:g} fps, {}; joint rotations Z-Y-X intrinsic, "
                       "the motion's own axes)",
                       out, bvh.joints.size(), bvh.num_frames, motion.fps, units));
  return 0;
}

}  // namespace
SF_REGISTER_COMMAND("export", "IK results npz -> BVH for animation tools", run_export);
}  // namespace skelformer::cli
