#include "skelformer/pipeline/capture.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <optional>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/log.h"
#include "skelformer/core/npy.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/io/calibration_io.h"
#include "skelformer/io/export_frame.h"
#include "skelformer/io/keypoints2d_io.h"
#include "skelformer/io/keypoints3d_io.h"
#include "skelformer/io/motion_bvh.h"
#include "skelformer/io/motion_gltf.h"
#include "skelformer/io/openpose_json_writer.h"
#include "skelformer/io/trc_io.h"
#include "skelformer/keypoints/layout.h"
#include "skelformer/triangulation/sequence.h"

namespace fs = std::filesystem;

namespace skelformer {

CaptureStage parse_capture_stage(const std::string& s) {
  if (s == "detect") return CaptureStage::kDetect;
  if (s == "triangulate") return CaptureStage::kTriangulate;
  if (s == "solve") return CaptureStage::kSolve;
  if (s == "export") return CaptureStage::kExport;
  SF_THROW("--from: '{}' (expected triangulate, solve or export)", s);
}

std::string capture_stage_name(CaptureStage s) {
  switch (s) {
    case CaptureStage::kDetect: return "detect";
    case CaptureStage::kTriangulate: return "triangulate";
    case CaptureStage::kSolve: return "solve";
    case CaptureStage::kExport: return "export";
  }
  return "?";
}

CapturePaths::CapturePaths(const std::string& out_dir) : dir(out_dir) {
  const fs::path d(out_dir);
  keypoints2d = (d / "keypoints2d.npz").string();
  openpose_dir = (d / "openpose").string();
  keypoints3d = (d / "keypoints3d.npz").string();
  trc = (d / "keypoints3d.trc").string();
  motion = (d / "motion.npz").string();
  bvh = (d / "motion.bvh").string();
  glb = (d / "motion.glb").string();
  overlay_dir = (d / "overlay").string();
  summary = (d / "summary.json").string();
}

std::vector<FrameIssue> keypoint_frame_issues(const Keypoints3D& k, int min_body_keypoints, bool require_legs) {
  const auto& layout = get_layout(k.layout);
  // The torso and limb points of COCO's 17 (the face's five say little about the pose).
  static const std::vector<std::string> kBody = {"left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
                                                 "left_wrist", "right_wrist", "left_hip", "right_hip",
                                                 "left_knee", "right_knee", "left_ankle", "right_ankle"};
  std::vector<int> body;
  for (const auto& n : kBody) body.push_back(layout.index(n));
  const int64_t K = k.num_keypoints;
  std::vector<FrameIssue> out(static_cast<size_t>(k.frames), FrameIssue::kNone);
  for (int64_t t = 0; t < k.frames; ++t) {
    auto has = [&](int j) { return j >= 0 && k.confidence[t * K + j] > 0; };
    int64_t any = 0, n_body = 0;
    for (int64_t j = 0; j < K; ++j) any += k.confidence[t * K + j] > 0;
    for (int j : body) n_body += has(j);
    const bool legs = (has(body[8]) || has(body[10])) && (has(body[9]) || has(body[11]));
    if (any == 0) out[t] = FrameIssue::kNoPerson;
    else if (n_body < min_body_keypoints || (require_legs && !legs)) out[t] = FrameIssue::kFewKeypoints;
  }
  return out;
}

void export_capture_motion(const MotionSequence& motion, const BodyModel& body, const CaptureScene& scene,
                           const std::string& bvh_path, double units_per_metre, const std::string& glb_path) {
  BvhExportOptions o;
  o.units_per_metre = units_per_metre;
  const MotionSequence exported = to_export_frame(motion, body, capture_export_frame(scene));
  write_bvh(bvh_path, motion_to_bvh(exported, body, o));
  if (!glb_path.empty()) write_glb(glb_path, motion_to_skinned_animation(exported, body));
}

ExportFrame capture_export_frame(const CaptureScene& scene) {
  SF_CHECK(scene.up.defined() && scene.up.numel() == 3);
  const auto u = scene.up.to(torch::kDouble).contiguous();
  ExportFrame f;
  f.up = {u[0].item<double>(), u[1].item<double>(), u[2].item<double>()};
  f.rotation = up_to_y_rotation(f.up);
  f.up_source = scene.up_source;
  f.floor = scene.floor_estimated;
  if (f.floor) f.offset = {0.0, -scene.floor_height, 0.0};  // E maps up to +Y: the height along up is export y
  return f;
}

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return CaptureSummary::kNaN;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

void require_file(const std::string& path, CaptureStage from, const char* made_by) {
  SF_THROW_IF(!fs::is_regular_file(path), "capture --from {}: {} is missing (the {} stage writes it; run from an earlier "
              "stage first)", capture_stage_name(from), path, made_by);
}

void remove_output(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) fs::remove_all(path, ec);
  else fs::remove(path, ec);
  SF_THROW_IF(ec && fs::exists(path), "{}: cannot remove the previous run's output ({})", path, ec.message());
}

// The folder outputs (openpose/, overlay/) are written under this name and renamed when complete.
std::string partial_name(const std::string& dir) { return dir + ".partial"; }

// Moves a completely written folder into place (the previous one was removed when this run started).
void commit_folder(const std::string& partial, const std::string& dir) {
  remove_output(dir);
  std::error_code ec;
  fs::rename(partial, dir, ec);
  SF_THROW_IF(ec, "{}: cannot move the finished folder {} into place ({})", dir, partial, ec.message());
}

// What an interrupted run (killed, power lost) leaves besides complete files: the temporaries of the atomic
// writes (`<output>.tmp.<pid>`), the folders still being written, and the staging file `motion.npz.staged.npz`
// that versions before 2026-12-18 wrote motion.npz through. None is an output; each is removed before a run
// starts, whatever stage it starts from.
void remove_interrupted_leftovers(const CapturePaths& P) {
  std::vector<std::string> names;
  for (const auto& p : {P.keypoints2d, P.keypoints3d, P.trc, P.motion, P.bvh, P.glb, P.summary})
    names.push_back(fs::path(p).filename().string());
  std::vector<fs::path> stale = {partial_name(P.openpose_dir), partial_name(P.overlay_dir), P.motion + ".staged.npz"};
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(P.dir, ec)) {
    const std::string n = e.path().filename().string();
    for (const auto& out : names)
      if (n.size() > out.size() + 5 && n.compare(0, out.size() + 5, out + ".tmp.") == 0) stale.push_back(e.path());
    if (n.rfind("motion.npz.staged.npz.tmp.", 0) == 0) stale.push_back(e.path());
  }
  for (const auto& p : stale)
    if (fs::exists(fs::symlink_status(p))) {
      log_info(fmt::format("capture: removing {}, left by an interrupted run", p.string()));
      remove_output(p.string());
    }
}

// The 0-d string `layout` of an npz (to read the project's own 2D npz back without being told its layout).
std::string npz_layout(const std::string& path) {
  const Npz npz = read_npz(path);
  return npz_get(npz, "layout", path, "string").to_strings().at(0);
}

NpyArray uint8_array(const std::vector<uint8_t>& v) {
  NpyArray a;
  a.dtype = DType::kUInt8;
  a.itemsize = 1;
  a.shape = {static_cast<int64_t>(v.size())};
  a.bytes.assign(v.begin(), v.end());
  return a;
}

// motion.npz: the IK results npz plus `valid` and `frame_issue`, in one atomic write.
void write_motion_npz(const std::string& path, const MotionSequence& m, const std::vector<FrameIssue>& issues) {
  std::vector<uint8_t> valid, codes;
  for (FrameIssue i : issues) {
    valid.push_back(i == FrameIssue::kNone ? 1 : 0);
    codes.push_back(static_cast<uint8_t>(i));
  }
  Npz extra;
  extra["valid"] = uint8_array(valid);
  extra["frame_issue"] = uint8_array(codes);
  write_amass_npz(path, m, std::move(extra));
}


void triangulation_stats(const Keypoints3D& k, CaptureSummary& s) {
  s.points = k.frames * k.num_keypoints;
  s.points_triangulated = 0;
  std::vector<double> err;
  for (int64_t i = 0; i < s.points; ++i) {
    if (!(k.confidence[i] > 0)) continue;
    ++s.points_triangulated;
    if (!k.reprojection_error.empty() && std::isfinite(k.reprojection_error[i])) err.push_back(k.reprojection_error[i]);
  }
  s.reprojection_median_px = quantile(err, 0.5);
  s.reprojection_p95_px = quantile(err, 0.95);
}

void solve_stats(const MotionSequence& m, const std::vector<FrameIssue>& issues, double fps, const GapPolicy& policy,
                 CaptureSummary& s) {
  std::vector<double> err;
  if (m.keypoint_error.defined()) {
    auto e = m.keypoint_error.to(torch::kDouble).contiguous();
    for (int64_t t = 0; t < e.numel(); ++t)
      if (issues[t] == FrameIssue::kNone && std::isfinite(e.data_ptr<double>()[t]))
        err.push_back(1000 * e.data_ptr<double>()[t]);
  }
  s.keypoint_error_median_mm = quantile(err, 0.5);
  s.keypoint_error_p95_mm = quantile(err, 0.95);
  s.gaps = find_gaps(issues, fps, policy);
  s.frames_valid = static_cast<int64_t>(std::count(issues.begin(), issues.end(), FrameIssue::kNone));
  s.frames_filled = s.frames_held = 0;
  for (const auto& g : s.gaps) (g.filled ? s.frames_filled : s.frames_held) += g.frames();
}

at::Tensor float_tensor(const std::vector<float>& v, std::vector<int64_t> shape) {
  return torch::from_blob(const_cast<float*>(v.data()), shape, torch::kFloat).clone();
}

std::string filter_description(const CaptureOptions& o) {
  if (!o.filter) return "off";
  std::string d = fmt::format("Butterworth low-pass, zero-phase (order {} forward and backward), {:g} Hz on the 3D "
                              "keypoints", o.keypoint_filter.order, o.keypoint_filter.cutoff_hz);
  if (o.pose_filter_cutoff_hz > 0)
    d += fmt::format(", {:g} Hz on the solved rotations (quaternions) and translation", o.pose_filter_cutoff_hz);
  return d;
}

}  // namespace

std::vector<FrameIssue> read_frame_issues(const std::string& path, int64_t frames) {
  const Npz npz = read_npz(path);
  std::vector<FrameIssue> out(static_cast<size_t>(frames), FrameIssue::kNone);
  auto it = npz.find("frame_issue");
  if (it == npz.end()) {
    if (auto v = npz.find("valid"); v != npz.end()) {
      const auto vals = v->second.to_ints();
      SF_THROW_IF(static_cast<int64_t>(vals.size()) != frames, "{}: 'valid' has {} values for {} frames", path,
                  vals.size(), frames);
      for (int64_t t = 0; t < frames; ++t)
        if (!vals[t]) out[t] = FrameIssue::kPoorFit;
    }
    return out;
  }
  const auto vals = it->second.to_ints();
  SF_THROW_IF(static_cast<int64_t>(vals.size()) != frames, "{}: 'frame_issue' has {} values for {} frames", path,
              vals.size(), frames);
  for (int64_t t = 0; t < frames; ++t) {
    SF_THROW_IF(vals[t] < 0 || vals[t] > 3, "{}: 'frame_issue' holds {} (expected 0..3)", path, vals[t]);
    out[t] = static_cast<FrameIssue>(vals[t]);
  }
  return out;
}

CaptureSummary run_capture(const CaptureOptions& opt) {
  SF_THROW_IF(opt.out_dir.empty(), "capture: no output folder (--out)");
  SF_THROW_IF(opt.calibration.empty(), "capture: no calibration (--calib)");
  const CapturePaths P(opt.out_dir);
  const CaptureStage from = opt.from;
  if (from == CaptureStage::kDetect) {
    SF_THROW_IF(opt.videos.empty() == opt.keypoints2d.empty(), "capture: give either --videos or --keypoints2d (with "
                "--layout)");
    SF_THROW_IF(!opt.keypoints2d.empty() && opt.layout.empty(), "capture --keypoints2d: --layout is required (the 2D "
                "files' layout, e.g. body25b, coco17, coco_wholebody133, blazepose33)");
  }
  if (from >= CaptureStage::kTriangulate && from < CaptureStage::kSolve) require_file(P.keypoints2d, from, "detect");
  if (from >= CaptureStage::kSolve) require_file(P.keypoints3d, from, "triangulate");
  if (from >= CaptureStage::kExport) require_file(P.motion, from, "solve");
  {
    std::error_code ec;
    fs::create_directories(opt.out_dir, ec);
    SF_THROW_IF(!fs::is_directory(opt.out_dir), "{}: cannot create the output folder ({})", opt.out_dir, ec.message());
  }
  // This run's stages replace the outputs they write; nothing of an earlier run survives beside them. The
  // summary goes first: it is written last, so a folder with a summary.json holds one complete run.
  remove_interrupted_leftovers(P);
  remove_output(P.summary);
  if (from <= CaptureStage::kDetect) remove_output(P.keypoints2d), remove_output(P.openpose_dir);
  if (from <= CaptureStage::kTriangulate) remove_output(P.keypoints3d), remove_output(P.trc);
  if (from <= CaptureStage::kSolve) remove_output(P.motion);
  remove_output(P.bvh);
  remove_output(P.glb);
  remove_output(P.overlay_dir);

  CalibrationReadOptions copt;
  copt.units = opt.calibration_units;
  const std::vector<Camera> cameras = read_calibration(opt.calibration, copt);
  // One video per calibrated camera, checked before the (slow) detection.
  SF_THROW_IF(from <= CaptureStage::kDetect && !opt.videos.empty() && opt.videos.size() != cameras.size(),
              "{}: the calibration has {} cameras but --videos gives {} videos (expected one video per camera, in the "
              "calibration's camera order)", opt.calibration, cameras.size(), opt.videos.size());
  // The 2D input, for messages that concern the calibration and the 2D keypoints together.
  std::string source_2d = P.keypoints2d;
  if (from <= CaptureStage::kDetect) {
    const auto& list = opt.videos.empty() ? opt.keypoints2d : opt.videos;
    source_2d.clear();
    for (const auto& x : list) source_2d += (source_2d.empty() ? "" : ", ") + x;
  }

  CaptureSummary sum;
  sum.cameras = static_cast<int64_t>(cameras.size());
  sum.input = from > CaptureStage::kDetect ? fmt::format("{} (--from {})", opt.out_dir, capture_stage_name(from))
              : !opt.videos.empty()       ? std::string("videos")
                                          : fmt::format("keypoints2d ({})", opt.layout);
  auto stage = [&](const char* name, bool per_camera) { sum.stages.push_back({name, false, 0.0, per_camera}); };
  auto stage_at = [&](size_t i) -> CaptureStageTiming& { return sum.stages.at(i); };
  stage("detect", true);
  stage("triangulate", true);
  stage("solve", false);
  stage("export", false);
  if (opt.overlay.every > 0 && !opt.videos.empty()) stage("overlay", true);

  // ---- detect (or read the 2D files) ----
  MultiViewKeypoints2D kp2;
  if (from <= CaptureStage::kDetect) {
    const auto t0 = Clock::now();
    if (!opt.videos.empty()) {
      log_info(fmt::format("capture: detect on {} videos", opt.videos.size()));
      WholeBodyDetector det(opt.detector);
      kp2 = detect_videos(det, opt.videos, opt.max_frames);
      if (opt.fps > 0) kp2.fps = opt.fps;
    } else {
      Progress bar("read 2D", static_cast<int64_t>(opt.keypoints2d.size()), "sources");
      Keypoints2DReadOptions ro;
      ro.layout = opt.layout;
      ro.fps = opt.fps;
      kp2 = read_keypoints2d(opt.keypoints2d, ro);
      bar.set(static_cast<int64_t>(opt.keypoints2d.size()));
      bar.finish(fmt::format("{} cameras x {} frames", kp2.cameras(), kp2.frames));
    }
    if (opt.max_frames > 0 && kp2.frames > opt.max_frames) {
      SF_CHECK(opt.videos.empty());
      MultiViewKeypoints2D cut;
      cut.layout = kp2.layout;
      cut.fps = kp2.fps;
      cut.camera_names = kp2.camera_names;
      cut.resize(kp2.cameras(), opt.max_frames, kp2.persons, kp2.num_keypoints);
      for (int64_t c = 0; c < kp2.cameras(); ++c)
        for (int64_t f = 0; f < opt.max_frames; ++f)
          for (int64_t p = 0; p < kp2.persons; ++p) {
            std::copy(kp2.at(c, f, p, 0), kp2.at(c, f, p, 0) + 3 * kp2.num_keypoints, cut.at(c, f, p, 0));
            cut.person_id(c, f, p) = kp2.person_id(c, f, p);
          }
      kp2 = std::move(cut);
    }
    if (!(kp2.fps > 0)) {
      log_warn("capture: the input carries no frame rate; assuming 30 fps (give --fps)");
      kp2.fps = 30;
    }
    // The JSON folders first, so that keypoints2d.npz (what --from triangulate reads) marks a complete stage.
    if (!opt.videos.empty() && opt.openpose_json) {
      const std::string partial = partial_name(P.openpose_dir);
      remove_output(partial);
      write_openpose_json_folders(kp2, partial);
      commit_folder(partial, P.openpose_dir);
    }
    write_keypoints2d_npz(P.keypoints2d, kp2);
    stage_at(0).ran = true;
    stage_at(0).seconds = since(t0);
  }
  // --from triangulate: the stage's keypoints2d.npz is streamed a block of frames at a time (docs/memory.md).
  std::unique_ptr<Keypoints2DBlocks> blocks;
  if (from == CaptureStage::kTriangulate) {
    Keypoints2DReadOptions ro;
    ro.layout = npz_layout(P.keypoints2d);
    ro.fps = opt.fps;
    blocks = open_keypoints2d({P.keypoints2d}, ro);
  }
  const MultiViewKeypoints2D& kp2_header = blocks ? blocks->header() : kp2;
  const double fps2 = kp2_header.fps > 0 ? kp2_header.fps : 30;

  // ---- triangulate ----
  Keypoints3D k3;
  if (from <= CaptureStage::kTriangulate) {
    const auto t0 = Clock::now();
    PersonSelectionOptions ps = opt.person_selection;
    ps.max_persons = 1;
    TriangulationResult tr;
    try {
      tr = blocks ? triangulate_sequence(cameras, *blocks, opt.triangulation, ps, true)
                  : triangulate_sequence(cameras, kp2, opt.triangulation, ps, true);
    } catch (const Error& e) {  // e.g. cameras that do not match the 2D views: name both inputs
      const std::string m = e.what();
      if (blocks && m.find(P.keypoints2d) != std::string::npos) throw;  // the 2D file's own error (a corrupt block)
      SF_THROW("{} with the 2D keypoints of {}: {}", opt.calibration, source_2d, m);
    }
    if (tr.persons.empty()) {  // nobody in any frame: an all-missing sequence, so the error names the frames
      k3.layout = kp2_header.layout;
      k3.frames = kp2_header.frames;
      k3.num_keypoints = kp2_header.num_keypoints;
      k3.keypoints.assign(static_cast<size_t>(k3.frames * k3.num_keypoints * 3), NAN);
      k3.confidence.assign(static_cast<size_t>(k3.frames * k3.num_keypoints), 0.f);
    } else {
      k3 = std::move(tr.persons[0]);
    }
    k3.fps = fps2;
    blocks.reset();
    kp2 = MultiViewKeypoints2D();  // not needed past here: a long capture need not hold it through the solve
    stage_at(1).ran = true;
    stage_at(1).seconds = since(t0);
  } else {
    k3 = read_keypoints3d_npz(P.keypoints3d);
    if (opt.fps > 0) k3.fps = opt.fps;
    if (!(k3.fps > 0)) k3.fps = 30;
  }
  sum.frames = k3.frames;
  sum.fps = k3.fps;
  sum.layout = k3.layout;
  triangulation_stats(k3, sum);

  // The scene (from the cameras and the raw keypoints) and the filtered keypoints the solve sees.
  sum.scene = estimate_capture_scene(cameras, k3, opt.up, opt.estimate_floor);
  log_info(fmt::format("capture: up {} ({}); floor {}", format_direction(sum.scene.up), sum.scene.up_source,
                       sum.scene.floor_estimated ? fmt::format("at {:.3f} m along up", sum.scene.floor_height)
                                                 : std::string("not estimated")));
  sum.filtered = opt.filter;
  sum.filter = filter_description(opt);
  std::optional<Keypoints3D> filtered;  // no copy of k3 when nothing is filtered
  if (opt.filter) filtered = filter_keypoints3d(k3, opt.keypoint_filter);
  const Keypoints3D& k3f = filtered ? *filtered : k3;
  if (from <= CaptureStage::kTriangulate) {
    const auto t0 = Clock::now();
    const std::string up = format_direction(sum.scene.up);
    TrcWriteOptions w;
    w.pose2sim_names = true;
    w.axes = up == "+y" ? TrcAxes::kYUp : TrcAxes::kZUp;
    if (up != "+y" && up != "+z")
      log_warn(fmt::format("capture: up is {}; the TRC is written with Pose2Sim's Z-up axis mapping", up));
    write_trc(P.trc, k3f, get_layout(k3.layout).names, w);
    // After the TRC, so that keypoints3d.npz (what --from solve reads) marks a complete stage.
    write_keypoints3d_npz(P.keypoints3d, k3);
    stage_at(1).seconds += since(t0);
  }

  // ---- solve ----
  std::optional<BodyModel> body;
  auto the_body = [&]() -> const BodyModel& {
    if (!body) body = load_body_model(opt.body);
    return *body;
  };
  MotionSequence motion;
  std::vector<FrameIssue> issues;
  if (from <= CaptureStage::kSolve) {
    const auto t0 = Clock::now();
    const int64_t F = k3f.frames, K = k3f.num_keypoints;
    issues = keypoint_frame_issues(k3f, opt.min_body_keypoints, opt.require_legs);
    std::vector<int64_t> solve_idx;
    for (int64_t t = 0; t < F; ++t)
      if (issues[t] == FrameIssue::kNone) solve_idx.push_back(t);
    SF_THROW_IF(solve_idx.empty(), "capture: none of the {} frames has a person with at least {} of the 12 torso "
                "and limb keypoints{} triangulated; nothing to solve (see the triangulation summary above)", F,
                opt.min_body_keypoints, opt.require_legs ? " and a knee or ankle of each leg" : "");
    SF_THROW_IF(opt.weights_path.empty(), "capture: no IK weights path");
    Progress bar("solve", static_cast<int64_t>(solve_idx.size()), "frames");
    IkSolver solver(load_skelformer_weights(opt.weights_path), the_body(), opt.weights_path);
    const at::Tensor idx = torch::tensor(solve_idx, torch::kLong);
    const at::Tensor kp = float_tensor(k3f.keypoints, {F, K, 3}).index_select(0, idx);
    const at::Tensor conf = float_tensor(k3f.confidence, {F, K}).index_select(0, idx);
    const SolveResult r = solver.solve(kp, conf, k3f.layout, opt.solve);
    bar.set(static_cast<int64_t>(solve_idx.size()));
    bar.finish();

    const int64_t S = r.betas.numel();
    at::Tensor poses = torch::zeros({F, r.poses.size(1)}, torch::kDouble);
    at::Tensor trans = torch::zeros({F, 3}, torch::kDouble);
    at::Tensor betas_pf = r.betas.to(torch::kFloat).reshape({1, S}).repeat({F, 1});
    at::Tensor kerr = torch::full({F}, NAN, torch::kFloat);
    poses.index_copy_(0, idx, r.poses.to(torch::kDouble));
    trans.index_copy_(0, idx, r.trans.to(torch::kDouble));
    betas_pf.index_copy_(0, idx, r.betas_per_frame.to(torch::kFloat));
    kerr.index_copy_(0, idx, r.keypoint_error.to(torch::kFloat));
    const auto e = r.keypoint_error.to(torch::kDouble).contiguous();
    for (size_t i = 0; i < solve_idx.size(); ++i) {
      const double v = e.data_ptr<double>()[i];
      if (!std::isfinite(v) || v > opt.max_fit_error_m) issues[solve_idx[i]] = FrameIssue::kPoorFit;
    }
    SF_THROW_IF(std::count(issues.begin(), issues.end(), FrameIssue::kNone) == 0, "capture: every solved frame's "
                "keypoint fit error is above {:.0f} mm; no frame is usable", 1000 * opt.max_fit_error_m);
    const std::vector<FrameGap> gaps = find_gaps(issues, k3f.fps, opt.gaps);
    fill_gaps(poses, trans, gaps);
    if (opt.filter && opt.pose_filter_cutoff_hz > 0) {
      TemporalFilterOptions pf = opt.keypoint_filter;
      pf.cutoff_hz = opt.pose_filter_cutoff_hz;
      poses = filter_axis_angle_poses(poses, k3f.fps, pf);
      trans = filter_columns(trans, k3f.fps, pf);
    }
    const at::Tensor betas = r.betas.to(torch::kDouble);
    // The joints a block of frames at a time (body.h joints_axis_angle): over every frame at once the forward
    // pass's workspace would be the peak of a long capture (docs/memory.md).
    motion.joints = joints_axis_angle(the_body(), poses, betas, trans).to(torch::kFloat);
    motion.poses = poses;
    motion.trans = trans;
    motion.betas = betas;
    motion.betas_per_frame = betas_pf;
    motion.keypoint_error = kerr;
    motion.fps = k3f.fps;
    motion.gender = "neutral";
    write_motion_npz(P.motion, motion, issues);
    stage_at(2).ran = true;
    stage_at(2).seconds = since(t0);
  } else {
    motion = read_amass_npz(P.motion);
    if (opt.fps > 0) motion.fps = opt.fps;
    SF_THROW_IF(!(motion.fps > 0), "{}: mocap_framerate is {} (expected > 0)", P.motion, motion.fps);
    issues = read_frame_issues(P.motion, motion.num_frames());
  }
  solve_stats(motion, issues, motion.fps, opt.gaps, sum);
  for (const auto& g : sum.gaps) log_info("capture: " + g.describe(motion.fps));

  // ---- export ----
  {
    const auto t0 = Clock::now();
    Progress bar("export", motion.num_frames(), "frames");
    export_capture_motion(motion, the_body(), sum.scene, P.bvh, opt.bvh_units_per_metre, P.glb);
    bar.set(motion.num_frames());
    bar.finish();
    stage_at(3).ran = true;
    stage_at(3).seconds = since(t0);
    log_info(fmt::format("capture: wrote {} and {} in the export frame (up {} -> +Y{})", P.bvh, P.glb, format_direction(sum.scene.up),
                         sum.scene.floor_estimated ? fmt::format(", floor {:.3f} m -> y = 0", sum.scene.floor_height)
                                                   : std::string()));
  }

  // ---- overlay ----
  if (opt.overlay.every > 0 && opt.videos.empty()) {
    log_warn("capture --overlay: no videos to draw on (the input is 2D keypoint files); no overlay written");
  } else if (opt.overlay.every > 0) {
    const auto t0 = Clock::now();
    const std::string partial = partial_name(P.overlay_dir);
    remove_output(partial);
    const auto files = write_capture_overlays(cameras, opt.videos, motion, the_body(), partial, opt.overlay);
    commit_folder(partial, P.overlay_dir);
    stage_at(4).ran = true;
    stage_at(4).seconds = since(t0);
    log_info(fmt::format("capture: wrote {} overlay files into {}", files.size(), P.overlay_dir));
  }

  for (const auto& [what, path] : std::vector<std::pair<std::string, std::string>>{
           {"keypoints2d", P.keypoints2d}, {"openpose", P.openpose_dir}, {"keypoints3d", P.keypoints3d},
           {"trc", P.trc}, {"motion", P.motion}, {"bvh", P.bvh}, {"glb", P.glb}, {"overlay", P.overlay_dir},
           {"summary", P.summary}})
    if (what == "summary" || fs::exists(path)) sum.outputs.emplace_back(what, path);
  write_file_atomic(P.summary, capture_summary_json(sum));
  return sum;
}

}  // namespace skelformer
