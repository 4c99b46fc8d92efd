#include "skelformer/pipeline/capture_summary.h"

#include <torch/torch.h>

#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace skelformer {
namespace {

nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }
nlohmann::json vec(const at::Tensor& t) {
  if (!t.defined()) return nullptr;
  auto c = t.to(torch::kDouble).contiguous();
  return std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
}
double round_to(double v, double step) { return std::isfinite(v) ? std::round(v / step) * step : v; }

}  // namespace

double CaptureSummary::ms_per_frame(const CaptureStageTiming& s) const {
  return frames > 0 && s.ran ? 1000.0 * s.seconds / static_cast<double>(frames) : kNaN;
}

double CaptureSummary::ms_per_4_camera_frame(const CaptureStageTiming& s) const {
  const double ms = ms_per_frame(s);
  return s.per_camera && cameras > 0 ? ms * 4.0 / static_cast<double>(cameras) : ms;
}

std::string format_capture_summary(const CaptureSummary& s) {
  std::string o = fmt::format("capture: {} frames at {:g} fps, {} cameras, input {}, layout {}\n", s.frames, s.fps,
                              s.cameras, s.input, s.layout);
  o += fmt::format("  {:<12} {:>9} {:>10} {:>16}\n", "stage", "seconds", "ms/frame", "ms/4-cam frame");
  for (const auto& st : s.stages) {
    if (!st.ran) {
      o += fmt::format("  {:<12} {:>9}\n", st.stage, "(from folder)");
      continue;
    }
    o += fmt::format("  {:<12} {:>9.2f} {:>10.1f} {:>16.1f}\n", st.stage, st.seconds, s.ms_per_frame(st),
                     s.ms_per_4_camera_frame(st));
  }
  o += fmt::format("  triangulated {} of {} keypoints ({:.1f} %), reprojection error median {:.2f} px, p95 {:.2f} px\n",
                   s.points_triangulated, s.points, s.points ? 100.0 * s.points_triangulated / s.points : 0.0,
                   s.reprojection_median_px, s.reprojection_p95_px);
  o += fmt::format("  filter: {}\n", s.filter);
  o += fmt::format("  solve: keypoint fit error median {:.1f} mm, p95 {:.1f} mm; {} frames solved from data, {} filled, "
                   "{} held\n", s.keypoint_error_median_mm, s.keypoint_error_p95_mm, s.frames_valid, s.frames_filled,
                   s.frames_held);
  for (const auto& g : s.gaps) o += "    " + g.describe(s.fps) + "\n";
  o += fmt::format("  up {} ({}); floor {}\n", format_direction(s.scene.up), s.scene.up_source,
                   s.scene.floor_estimated ? fmt::format("{:.3f} m along up", s.scene.floor_height)
                                           : std::string("not estimated (0)"));
  for (const auto& [what, path] : s.outputs) o += fmt::format("  {:<12} {}\n", what, path);
  return o;
}

std::string capture_summary_json(const CaptureSummary& s) {
  nlohmann::json j;
  j["input"] = s.input;
  j["layout"] = s.layout;
  j["frames"] = s.frames;
  j["cameras"] = s.cameras;
  j["fps"] = s.fps;
  nlohmann::json stages = nlohmann::json::object();
  for (const auto& st : s.stages) {
    nlohmann::json e;
    e["ran"] = st.ran;
    e["seconds"] = st.ran ? number(round_to(st.seconds, 1e-4)) : nlohmann::json(nullptr);
    e["ms_per_frame"] = number(round_to(s.ms_per_frame(st), 1e-3));
    e["ms_per_4_camera_frame"] = number(round_to(s.ms_per_4_camera_frame(st), 1e-3));
    stages[st.stage] = e;
  }
  j["stages"] = stages;
  j["triangulation"] = {{"points", s.points},
                        {"triangulated", s.points_triangulated},
                        {"triangulated_share", s.points ? number(static_cast<double>(s.points_triangulated) / s.points)
                                                        : nlohmann::json(nullptr)},
                        {"reprojection_error_median_px", number(s.reprojection_median_px)},
                        {"reprojection_error_p95_px", number(s.reprojection_p95_px)}};
  j["filter"] = {{"on", s.filtered}, {"description", s.filter}};
  nlohmann::json gaps = nlohmann::json::array();
  for (const auto& g : s.gaps) {
    nlohmann::json e;
    e["first_frame"] = g.begin;
    e["last_frame"] = g.end - 1;
    e["frames"] = g.frames();
    e["seconds"] = s.fps > 0 ? number(g.frames() / s.fps) : nlohmann::json(nullptr);
    e["action"] = g.filled ? "filled" : "held";
    if (!g.filled) e["held_frame"] = g.hold_frame;
    nlohmann::json reasons = nlohmann::json::object();
    for (const auto& [issue, n] : g.issues) reasons[frame_issue_name(issue)] = n;
    e["reasons"] = reasons;
    gaps.push_back(e);
  }
  j["solve"] = {{"keypoint_error_median_mm", number(s.keypoint_error_median_mm)},
                {"keypoint_error_p95_mm", number(s.keypoint_error_p95_mm)},
                {"frames_valid", s.frames_valid},
                {"frames_filled", s.frames_filled},
                {"frames_held", s.frames_held},
                {"gaps", gaps}};
  j["scene"] = {{"up", vec(s.scene.up)},
                {"up_source", s.scene.up_source},
                {"camera_up", vec(s.scene.camera_up)},
                {"body_up", vec(s.scene.body_up)},
                {"floor_height_m", s.scene.floor_estimated ? number(s.scene.floor_height) : nlohmann::json(nullptr)}};
  nlohmann::json outputs = nlohmann::json::object();
  for (const auto& [what, path] : s.outputs) outputs[what] = path;
  j["outputs"] = outputs;
  return j.dump(2) + "\n";
}

}  // namespace skelformer
