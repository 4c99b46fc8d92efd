// skelformer triangulate: calibration + per-camera 2D keypoints -> 3D keypoints (npz / TRC / CSV).
#include <filesystem>

#include "command.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/io/calibration_io.h"
#include "skelformer/io/keypoints2d_io.h"
#include "skelformer/io/keypoints3d_io.h"
#include "skelformer/io/trc_io.h"
#include "skelformer/keypoints/layout.h"
#include "skelformer/triangulation/sequence.h"

namespace skelformer::cli {
namespace {

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

int run_triangulate(const std::vector<std::string>& args) {
  CLI::App app{"Triangulate per-camera 2D keypoints into 3D keypoints (confidence-weighted DLT with view rejection)",
               "skelformer triangulate"};
  std::string calib, layout, output_layout, out, selection = "combinations", units = "auto", axes = "zup", image_size;
  std::vector<std::string> sources;
  TriangulationOptions topt;
  PersonSelectionOptions popt;
  Keypoints2DReadOptions ropt;
  bool unweighted = false, pose2sim_names = false;
  app.add_option("--calib", calib, "Calibration: Pose2Sim/anipose/FreeMoCap .toml, EasyMocap intri.yml/extri.yml (or "
                                   "their folder), OpenCV .yml/.xml, or .json")->required();
  app.add_option("--keypoints2d", sources, "One folder of OpenPose JSON per camera, a folder of such folders, "
                                           "MMPose/COCO/MediaPipe .json or .csv per camera, or one 2D .npz")->required();
  app.add_option("--layout", layout, "Keypoint layout of the 2D files: " + [] {
    std::string s;
    for (const auto& n : layout_names()) s += (s.empty() ? "" : ", ") + n;
    return s;
  }())->required();
  app.add_option("--output-layout", output_layout, "Convert to this layout by keypoint name (default: --layout)");
  app.add_option("--threshold", topt.score_threshold, "Scores below this are occluded")->capture_default_str();
  app.add_option("--max-reproj", topt.max_reprojection_px, "Drop views while the mean reprojection error (px) is above this")
      ->capture_default_str();
  app.add_option("--min-views", topt.min_views, "Fewest views for a 3D point")->capture_default_str();
  app.add_flag("--undistort", topt.undistort, "Undistort the 2D keypoints with the calibration's distortion first");
  app.add_option("--selection", selection, "View selection: combinations (Pose2Sim), greedy, ransac, none")->capture_default_str();
  app.add_flag("--unweighted", unweighted, "Do not weight DLT rows by the detector score");
  app.add_option("--persons", popt.max_persons, "Persons to output (0 = all found); several go to OUT_P1, OUT_P2, ...")
      ->capture_default_str();
  app.add_option("--max-view-error", popt.max_view_error_px, "Person selection: a view whose median error (px) is above "
                                                             "this is not part of the person")->capture_default_str();
  app.add_option("--calib-units", units, "Translation units in the calibration: auto, m, mm")->capture_default_str();
  app.add_option("--fps", ropt.fps, "Frame rate recorded in the outputs (0 = unknown)")->capture_default_str();
  app.add_option("--image-size", image_size, "WxH, for normalised (MediaPipe) coordinates");
  app.add_flag("--strict-frames", ropt.strict_frames, "Error when cameras have different frame counts (default: pad, warn)");
  app.add_flag("--skip-bad-files", ropt.skip_bad_files, "Treat malformed frame files as empty frames (warned)");
  app.add_option("--trc-axes", axes, "TRC axes: zup (world z up -> TRC (y, z, x), Pose2Sim) or yup")->capture_default_str();
  app.add_flag("--pose2sim-names", pose2sim_names, "TRC marker names as Pose2Sim writes them (RHip, LKnee, ...)");
  app.add_option("--out", out, "Output .npz (3D keypoints), .trc or .csv")->required();
  if (int rc = parse_args(app, args); rc >= 0) return rc;

  topt.selection = parse_view_selection(selection);
  topt.weight_by_score = !unweighted;
  ropt.layout = layout;
  ropt.output_layout = output_layout;
  if (!image_size.empty()) {
    const auto x = image_size.find('x');
    SF_THROW_IF(x == std::string::npos, "--image-size: expected WxH, got '{}'", image_size);
    try {
      ropt.image_width = std::stoi(image_size.substr(0, x));
      ropt.image_height = std::stoi(image_size.substr(x + 1));
    } catch (const std::logic_error&) {
      SF_THROW("--image-size: expected WxH, got '{}'", image_size);
    }
  }
  const std::filesystem::path out_path(out);
  const std::string ext = out_path.extension().string();
  SF_THROW_IF(ext != ".npz" && ext != ".trc" && ext != ".csv", "--out: expected a .npz, .trc or .csv file, got '{}'", out);
  const TrcAxes trc_axes = parse_trc_axes(axes);

  CalibrationReadOptions copt;
  copt.units = units;
  const std::vector<Camera> cameras = read_calibration(calib, copt);
  // The project's 2D npz is streamed a block of frames at a time; other sources are read whole (docs/memory.md).
  const std::unique_ptr<Keypoints2DBlocks> input = open_keypoints2d(sources, ropt);
  const MultiViewKeypoints2D& kp = input->header();  // sizes and names: [C, F, P, K, 3]
  log_info(fmt::format("{} cameras, {} views, {} frames, up to {} persons per view, layout {} ({} keypoints)",
                       cameras.size(), kp.cameras(), kp.frames, kp.persons, kp.layout, kp.num_keypoints));
  const std::string source_2d = join(sources);  // for the messages that concern both inputs
  TriangulationResult res;
  try {
    res = triangulate_sequence(cameras, *input, topt, popt, true);
  } catch (const Error& e) {  // e.g. cameras that do not match the 2D views
    const std::string m = e.what();
    // A message that already names the 2D file (a corrupt block, its CRC) is the file's own error.
    if (sources.size() == 1 && m.find(sources[0]) != std::string::npos) throw;
    SF_THROW("{} with the 2D keypoints of {}: {}", calib, source_2d, m);
  }
  // Nothing triangulated (cameras paired with the wrong views, no person seen by two cameras ...): an error, and no
  // file of missing points.
  std::vector<std::string> camera_names;
  for (const auto& c : cameras) camera_names.push_back(c.name);
  SF_THROW_IF(res.persons.empty() || res.summary.points_valid == 0,
              "{} with the 2D keypoints of {}: no keypoint could be triangulated in any of the {} frames (do the "
              "calibration's cameras [{}] match the 2D views [{}]?)",
              calib, source_2d, kp.frames, join(camera_names), join(kp.camera_names));
  const auto& names = get_layout(kp.layout).names;
  for (size_t n = 0; n < res.persons.size(); ++n) {
    std::string path = out;
    if (res.persons.size() > 1)
      path = (out_path.parent_path() / (out_path.stem().string() + "_P" + std::to_string(n + 1) + ext)).string();
    if (ext == ".npz") {
      write_keypoints3d_npz(path, res.persons[n]);
    } else if (ext == ".trc") {
      TrcWriteOptions w;
      w.axes = trc_axes;
      w.pose2sim_names = pose2sim_names;
      write_trc(path, res.persons[n], names, w);
    } else {
      write_keypoints3d_csv(path, res.persons[n], names);
    }
    log_info("wrote " + path);
  }
  std::printf("%s", format_summary(res.summary).c_str());
  return 0;
}

}  // namespace

SF_REGISTER_COMMAND("triangulate", "2D keypoints per camera + calibration -> 3D keypoints (npz, TRC, CSV)", run_triangulate);

}  // namespace skelformer::cli
