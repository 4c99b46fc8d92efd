// skelformer demo: the whole capture on the real capture shipped in data/demo (the Pose2Sim balancing trial: four
// calibrated 60 fps videos), with the overlay, into one folder.
#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "command.h"
#include "skelformer/core/check.h"
#include "skelformer/detect/wholebody_detector.h"
#include "skelformer/ik/weights.h"
#include "skelformer/pipeline/capture.h"

namespace fs = std::filesystem;

namespace skelformer::cli {
namespace {

int run_demo_command(const std::vector<std::string>& args) {
  CLI::App app{"The whole capture on the real 4-camera capture in data/demo (Pose2Sim's balancing trial, 100 frames "
               "at 60 fps): detect -> triangulate -> filter -> solve -> export, plus the overlay.\nWrites into --out "
               "what `skelformer capture` writes (docs/capture.md).",
               "skelformer demo"};
  std::string out = "demo", data = std::string(SKELFORMER_SOURCE_DIR) + "/data/demo", models;
  int overlay = 25;
  app.add_option("--out", out, "output folder")->capture_default_str();
  app.add_option("--overlay", overlay, "draw the fitted body on every N-th frame (0 = off)")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--data", data, "the demo's data folder")->capture_default_str();
  app.add_option("--models", models, "detector model directory (default: $SKELFORMER_MODELS, else <source>/models)");
  if (int rc = parse_args(app, args); rc >= 0) return rc;

  const fs::path d(data);
  CaptureOptions o;
  o.calibration = (d / "Calib_qualisys.toml").string();
  for (int c = 1; c <= 4; ++c) o.videos.push_back((d / ("cam0" + std::to_string(c) + ".mp4")).string());
  std::vector<std::string> missing;
  for (const auto& f : o.videos)
    if (!fs::is_regular_file(f)) missing.push_back(f);
  if (!fs::is_regular_file(o.calibration)) missing.push_back(o.calibration);
  if (!missing.empty()) {
    std::string list;
    for (const auto& m : missing) list += "\n  " + m;
    SF_THROW("demo: the demo capture is missing from {} (it ships in the repository's data/demo: cam01..04.mp4 and "
             "Calib_qualisys.toml); missing:{}", data, list);
  }
  o.out_dir = out;
  o.overlay.every = overlay;
  o.detector.models_dir = resolve_models_dir(models, std::string(SKELFORMER_SOURCE_DIR) + "/models");
  o.weights_path = resolve_weights_path("", SKELFORMER_SOURCE_DIR);

  const CaptureSummary s = run_capture(o);
  std::printf("%s", format_capture_summary(s).c_str());
  const CapturePaths P(out);
  std::printf("\nopen the results:\n");
  std::printf("  %-30s %s\n", "BVH (Blender, MotionBuilder)", P.bvh.c_str());
  std::printf("  %-30s %s\n", "glb (Blender, game engines)", P.glb.c_str());
  std::printf("  %-30s %s\n", "TRC markers (OpenSim)", P.trc.c_str());
  std::printf("  %-30s %s\n", "motion npz (AMASS-style)", P.motion.c_str());
  if (overlay > 0 && fs::is_directory(P.overlay_dir)) {
    std::vector<std::string> pngs;
    for (const auto& e : fs::directory_iterator(P.overlay_dir))
      if (e.path().extension() == ".png") pngs.push_back(e.path().string());
    std::sort(pngs.begin(), pngs.end());
    std::printf("  %-30s %s (%zu PNGs)\n", "overlay images", P.overlay_dir.c_str(), pngs.size());
    for (const auto& p : pngs) std::printf("    %s\n", p.c_str());
  }
  return 0;
}

}  // namespace
SF_REGISTER_COMMAND("demo", "the whole capture on the real 4-camera capture in data/demo, with overlay images",
                    run_demo_command);
}  // namespace skelformer::cli
