// The capture against a synthetic studio's truth; see studio_benchmark.h.
#include "skelformer/pipeline/studio_benchmark.h"

#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <filesystem>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/geometry/metrics.h"
#include "skelformer/ik/mirroring.h"
#include "skelformer/io/keypoints3d_io.h"
#include "skelformer/keypoints/layout.h"
#include "skelformer/render/plot.h"

namespace fs = std::filesystem;

namespace skelformer {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Median of x [N] over mask [N] (NaN when the mask is empty).
double masked_median(const at::Tensor& x, const at::Tensor& mask) {
  auto v = x.masked_select(mask);
  return v.numel() > 0 ? v.median().item<double>() : std::nan("");
}

struct Posed {
  at::Tensor vertices, joints, keypoints;  // [F, V, 3], [F, J, 3], [F, K, 3] float
};

Posed pose_motion(const BodyModel& body, const MotionSequence& m, const std::string& layout) {
  torch::NoGradGuard ng;
  const int64_t F = m.num_frames();
  auto betas = m.betas.defined() && m.betas.numel() > 0 ? m.betas.to(torch::kFloat).unsqueeze(0)
                                                        : torch::zeros({1, body.num_betas()});
  Posed p;
  p.vertices = torch::empty({F, body.num_vertices(), 3});
  p.joints = torch::empty({F, body.num_joints(), 3});
  for (int64_t s = 0; s < F; s += 256) {
    const int64_t e = std::min(F, s + 256);
    auto out = forward_axis_angle(body, m.poses.slice(0, s, e).to(torch::kFloat), betas,
                                  m.trans.slice(0, s, e).to(torch::kFloat));
    p.vertices.slice(0, s, e).copy_(out.vertices.cpu());
    p.joints.slice(0, s, e).copy_(out.joints.cpu());
  }
  p.keypoints = regress_keypoints(body, layout, p.vertices);
  return p;
}

}  // namespace

StudioBenchmarkResult run_studio_benchmark(const BodyModel& body, const MotionSequence& motion,
                                           const std::string& name, const StudioBenchmarkOptions& opt) {
  SF_THROW_IF(opt.work_dir.empty(), "bench studio: no work folder given");
  const fs::path dir = fs::path(opt.work_dir) / name;
  const std::string studio_dir = (dir / "studio").string(), capture_dir = (dir / "capture").string();
  SF_THROW_IF(fs::exists(capture_dir), "bench studio: {} exists; remove it or choose another --out", capture_dir);
  StudioBenchmarkResult r;
  r.name = name;
  r.frames = motion.num_frames();
  SF_THROW_IF(r.frames < 1, "bench studio: clip '{}' has no frame", name);

  auto t0 = std::chrono::steady_clock::now();
  auto studio = write_studio(body, motion, opt.studio, studio_dir);
  r.render_seconds = seconds_since(t0);

  CaptureOptions co = opt.capture;
  co.calibration = (fs::path(studio_dir) / "calibration.toml").string();
  co.videos.clear();
  co.keypoints2d.clear();
  for (const auto& cam : studio.cameras) co.videos.push_back((fs::path(studio_dir) / cam.name).string());
  co.fps = motion.fps;
  co.out_dir = capture_dir;
  co.openpose_json = false;
  co.overlay.every = 0;
  t0 = std::chrono::steady_clock::now();
  auto summary = run_capture(co);
  r.capture_seconds = seconds_since(t0);
  if (!opt.keep_images) {
    std::error_code ec;
    for (const auto& v : co.videos) fs::remove_all(v, ec);
  }
  r.triangulated_share = summary.points > 0 ? static_cast<double>(summary.points_triangulated) / summary.points : 0;

  const CapturePaths paths(capture_dir);
  const MotionSequence got = read_amass_npz(paths.motion);
  SF_THROW_IF(got.num_frames() != r.frames, "bench studio: the capture of '{}' has {} frames, the motion {}", name,
              got.num_frames(), r.frames);
  auto valid = torch::empty({r.frames}, torch::kBool);  // [F] solved from data
  const auto issues = read_frame_issues(paths.motion, r.frames);
  for (int64_t t = 0; t < r.frames; ++t) valid[t] = issues[t] == FrameIssue::kNone;
  r.valid_frames = valid.sum().item<int64_t>();

  const Keypoints3D k3 = read_keypoints3d_npz(paths.keypoints3d);
  const std::string& layout = k3.layout;
  const auto truth = pose_motion(body, motion, layout);
  const auto fitted = pose_motion(body, got, layout);

  // Mesh and joints (frames solved from data; every frame for mpvpe_all_frames_mm).
  auto ve = point_errors(fitted.vertices, truth.vertices);  // [F, V] float64
  auto body_vertex = std::get<1>(body.weights.max(1)).lt(kSmplhBodyJoints).cpu();  // [V]
  r.mpvpe_all_frames_mm = 1000.0 * ve.mean().item<double>();
  if (r.valid_frames > 0) {
    auto vi = valid.nonzero().squeeze(1);
    auto vev = ve.index_select(0, vi);
    r.mpvpe_mm = 1000.0 * vev.mean().item<double>();
    r.mpvpe_body_mm = 1000.0 * vev.index_select(1, body_vertex.nonzero().squeeze(1)).mean().item<double>();
    r.pa_mpvpe_mm = 1000.0 * pa_mpvpe(fitted.vertices.index_select(0, vi), truth.vertices.index_select(0, vi));
    r.mpjpe_body_mm = 1000.0 * mpjpe(fitted.joints.index_select(0, vi).slice(1, 0, kSmplhBodyJoints),
                                     truth.joints.index_select(0, vi).slice(1, 0, kSmplhBodyJoints));
  } else {
    r.mpvpe_mm = r.mpvpe_body_mm = r.pa_mpvpe_mm = r.mpjpe_body_mm = std::nan("");
  }

  // Per keypoint: the triangulated detections and the fitted body against the truth.
  const int64_t K = k3.num_keypoints;
  SF_THROW_IF(truth.keypoints.size(1) != K, "bench studio: layout '{}' has {} keypoints in the body, {} in {}",
              layout, truth.keypoints.size(1), K, paths.keypoints3d);
  auto det = torch::from_blob(const_cast<float*>(k3.keypoints.data()), {r.frames, K, 3}, torch::kFloat).clone();
  auto conf = torch::from_blob(const_cast<float*>(k3.confidence.data()), {r.frames, K}, torch::kFloat).clone();
  auto seen = conf > 0;
  auto diff = torch::where(seen.unsqueeze(-1), det - truth.keypoints, torch::zeros({}, det.options()));
  auto det_err = diff.norm(2, -1);                                                      // [F, K]
  auto fit_err = (fitted.keypoints - truth.keypoints).norm(2, -1);                      // [F, K]
  const auto& names = get_layout(layout).names;
  auto valid_k = valid.unsqueeze(1).expand({r.frames, K});
  for (int64_t k = 0; k < K; ++k) {
    r.keypoint_names.push_back(k < static_cast<int64_t>(names.size()) ? names[k] : std::to_string(k));
    const bool any = seen.select(1, k).any().item<bool>();
    r.detection_error_mm.push_back(1000.0 * masked_median(det_err.select(1, k), seen.select(1, k)));
    // The per-axis median of the offsets: a few gross detection errors (a swapped side) would dominate a mean.
    double off = std::nan("");
    if (any) {
      auto d = diff.select(1, k).index_select(0, seen.select(1, k).nonzero().squeeze(1));  // [n, 3]
      off = 1000.0 * std::get<0>(d.median(0)).norm().item<double>();
    }
    r.detection_offset_mm.push_back(off);
    r.fitted_keypoint_error_mm.push_back(1000.0 * masked_median(fit_err.select(1, k), valid_k.select(1, k)));
  }
  log_info(fmt::format("bench studio: {}: {} frames ({} solved from data), MPVPE {:.1f} mm, body MPJPE {:.1f} mm",
                       name, r.frames, r.valid_frames, r.mpvpe_mm, r.mpjpe_body_mm));
  return r;
}

StudioBenchmarkResult mean_studio_result(const std::vector<StudioBenchmarkResult>& results) {
  StudioBenchmarkResult m;
  m.name = "mean";
  if (results.empty()) return m;
  const double n = static_cast<double>(results.size());
  m.keypoint_names = results[0].keypoint_names;
  const size_t K = m.keypoint_names.size();
  auto list_mean = [&](std::vector<double> StudioBenchmarkResult::*member) {
    std::vector<double> out(K, std::nan(""));
    for (size_t k = 0; k < K; ++k) {
      double s = 0;
      int c = 0;
      for (const auto& r : results)
        if (k < (r.*member).size() && std::isfinite((r.*member)[k])) s += (r.*member)[k], ++c;
      if (c > 0) out[k] = s / c;
    }
    return out;
  };
  m.detection_error_mm = list_mean(&StudioBenchmarkResult::detection_error_mm);
  m.detection_offset_mm = list_mean(&StudioBenchmarkResult::detection_offset_mm);
  m.fitted_keypoint_error_mm = list_mean(&StudioBenchmarkResult::fitted_keypoint_error_mm);
  for (const auto& r : results) {
    m.frames += r.frames;
    m.valid_frames += r.valid_frames;
    m.triangulated_share += r.triangulated_share / n;
    m.mpvpe_mm += r.mpvpe_mm / n;
    m.mpvpe_body_mm += r.mpvpe_body_mm / n;
    m.pa_mpvpe_mm += r.pa_mpvpe_mm / n;
    m.mpjpe_body_mm += r.mpjpe_body_mm / n;
    m.mpvpe_all_frames_mm += r.mpvpe_all_frames_mm / n;
    m.render_seconds += r.render_seconds;
    m.capture_seconds += r.capture_seconds;
  }
  return m;
}

namespace {

std::string mm(double v) { return std::isfinite(v) ? fmt::format("{:.1f}", v) : "-"; }

std::vector<StudioBenchmarkResult> with_mean(const std::vector<StudioBenchmarkResult>& clips) {
  auto all = clips;
  if (clips.size() > 1) all.push_back(mean_studio_result(clips));
  return all;
}

}  // namespace

std::string studio_benchmark_markdown(const std::vector<StudioBenchmarkResult>& clips, const std::string& title) {
  std::string md = "# " + title + "\n\n";
  md += "Frames solved from data only (filled or held frames are left out of the figures but counted).\n\n";
  md += "| clip | frames | solved | triangulated | MPVPE | body vertices | PA-MPVPE | body MPJPE (22) | MPVPE, all "
        "frames |\n|---|---|---|---|---|---|---|---|---|\n";
  const auto all = with_mean(clips);
  for (const auto& r : all)
    md += fmt::format("| {} | {} | {} | {:.1f} % | {} mm | {} mm | {} mm | {} mm | {} mm |\n", r.name, r.frames,
                      r.valid_frames, 100 * r.triangulated_share, mm(r.mpvpe_mm), mm(r.mpvpe_body_mm),
                      mm(r.pa_mpvpe_mm), mm(r.mpjpe_body_mm), mm(r.mpvpe_all_frames_mm));
  if (all.empty()) return md;
  const auto& m = all.back();
  md += "\nPer keypoint (" + std::string(clips.size() > 1 ? "mean over the clips" : "the clip") +
        "): median distance of the triangulated detections from the truth body's keypoints, the length of their "
        "median offset (per axis: what a learned regressor can absorb), and the median distance of the captured body's "
        "keypoints from the truth's.\n\n| # | keypoint | detections | median offset | captured body |\n"
        "|---|---|---|---|---|\n";
  for (size_t k = 0; k < m.keypoint_names.size(); ++k)
    md += fmt::format("| {} | {} | {} mm | {} mm | {} mm |\n", k, m.keypoint_names[k], mm(m.detection_error_mm[k]),
                      mm(m.detection_offset_mm[k]), mm(m.fitted_keypoint_error_mm[k]));
  return md;
}

std::string studio_benchmark_csv(const std::vector<StudioBenchmarkResult>& clips) {
  std::string csv =
      "clip,frames,solved,triangulated,mpvpe_mm,mpvpe_body_mm,pa_mpvpe_mm,mpjpe_body_mm,mpvpe_all_frames_mm,"
      "keypoint,detection_error_mm,detection_offset_mm,captured_keypoint_error_mm\n";
  auto num = [](double v) { return std::isfinite(v) ? fmt::format("{:.3f}", v) : std::string(); };
  for (const auto& r : with_mean(clips))
    for (size_t k = 0; k < r.keypoint_names.size(); ++k)
      csv += fmt::format("{},{},{},{:.4f},{},{},{},{},{},{},{},{},{}\n", r.name, r.frames, r.valid_frames,
                         r.triangulated_share, num(r.mpvpe_mm), num(r.mpvpe_body_mm), num(r.pa_mpvpe_mm),
                         num(r.mpjpe_body_mm), num(r.mpvpe_all_frames_mm), r.keypoint_names[k],
                         num(r.detection_error_mm[k]), num(r.detection_offset_mm[k]),
                         num(r.fitted_keypoint_error_mm[k]));
  return csv;
}

void write_studio_benchmark_plot(const StudioBenchmarkResult& m, const std::string& path) {
  LinePlot p;
  p.title = "Keypoints against the truth (" + m.name + ")";
  p.x_label = "keypoint (layout index)";
  p.y_label = "mm";
  const std::vector<std::pair<std::string, const std::vector<double>*>> lists = {
      {"detections (median)", &m.detection_error_mm},
      {"detections: median offset", &m.detection_offset_mm},
      {"captured body (median)", &m.fitted_keypoint_error_mm}};
  for (const auto& [label, v] : lists) {
    PlotSeries s;
    s.label = label;
    for (size_t k = 0; k < v->size(); ++k) s.x.push_back(static_cast<double>(k)), s.y.push_back((*v)[k]);
    p.series.push_back(s);
  }
  write_png(render_line_plot(p, 900, 420), path);
}

}  // namespace skelformer
