#include "skelformer/train/accuracy_benchmark.h"

#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <map>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/geometry/metrics.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/render/plot.h"
#include "skelformer/train/pose_statistics.h"

namespace skelformer {
namespace {

// One clip's ground truth, fixed over the conditions.
struct Truth {
  at::Tensor rotations;  // [F, J, 3, 3]
  at::Tensor joints;     // [F, J, 3]
  at::Tensor vertices;   // [F, V, 3]
  at::Tensor keypoints;  // [F, K, 3] clean
  double fps = 30;
};

Truth make_truth(const BodyModel& body, const std::string& layout, const PoseClip& c, int64_t S, int64_t window,
                 const at::Tensor& rest) {
  auto R = c.rotations, T = c.trans;
  const int64_t n = R.size(0);
  if (window > 0 && n > window) {
    const int64_t s = (n - window) / 2;
    R = R.slice(0, s, s + window), T = T.slice(0, s, s + window);
  }
  R = R.clone();
  const int64_t F = R.size(0);
  if (!c.has_hands) R.slice(1, 22, 52).copy_(random_hand_poses(F, rest));
  auto betas = torch::randn({1, S});
  Truth t;
  t.rotations = R;
  t.fps = c.fps > 0 ? c.fps : 30.0;
  std::vector<at::Tensor> j, v, k;
  for (int64_t s = 0; s < F; s += 256) {
    const int64_t e = std::min(F, s + 256);
    auto out = forward(body, R.slice(0, s, e).to(body.device()), betas.expand({e - s, S}).to(body.device()),
                       T.slice(0, s, e).to(body.device()));
    k.push_back(regress_keypoints(body, layout, out.vertices).cpu());
    j.push_back(out.joints.cpu());
    v.push_back(out.vertices.cpu());
  }
  t.joints = torch::cat(j), t.vertices = torch::cat(v), t.keypoints = torch::cat(k);
  return t;
}

struct Sums {
  int64_t frames = 0;
  double mpjpe = 0, pa_mpjpe = 0, mpvpe = 0, pa_mpvpe = 0, pck = 0, auc = 0, rot = 0, body_rot = 0, seconds = 0;
};

const AccuracyRow* find_row(const std::vector<AccuracyRow>& rows, const std::string& solver, const std::string& sweep,
                            double noise_m, double occlusion) {
  for (const auto& r : rows)
    if (r.solver == solver && r.condition.sweep == sweep && std::abs(r.condition.noise_m - noise_m) < 1e-9 &&
        std::abs(r.condition.occlusion - occlusion) < 1e-9)
      return &r;
  return nullptr;
}

std::vector<std::string> solver_order(const std::vector<AccuracyRow>& rows) {
  std::vector<std::string> names;
  for (const auto& r : rows)
    if (std::find(names.begin(), names.end(), r.solver) == names.end()) names.push_back(r.solver);
  return names;
}

}  // namespace

const std::vector<std::string>& end_effector_keypoints() {
  static const std::vector<std::string> names = {"nose",       "left_wrist", "right_wrist", "left_ankle",
                                                 "right_ankle", "left_hip",   "right_hip"};
  return names;
}

std::vector<AccuracyCondition> accuracy_conditions(const std::vector<double>& noise_mm,
                                                   const std::vector<double>& occlusion, bool end_effectors) {
  std::vector<AccuracyCondition> c;
  for (double n : noise_mm) {
    SF_THROW_IF(!(n >= 0), "bench accuracy: noise sigma must be >= 0 mm, got {}", n);
    c.push_back({"noise", n / 1000.0, 0.0, false});
  }
  for (double o : occlusion) {
    SF_THROW_IF(!(o >= 0 && o < 1), "bench accuracy: occlusion must be in [0, 1), got {}", o);
    c.push_back({"occlusion", 0.0, o, false});
  }
  if (end_effectors) c.push_back({"end effectors", 0.0, 0.0, true});
  return c;
}

std::vector<AccuracyRow> run_accuracy_benchmark(const std::vector<AccuracyEntry>& entries,
                                                const std::vector<PoseClip>& clips, const AccuracyBenchOptions& opt) {
  SF_THROW_IF(entries.empty(), "bench accuracy: no solver to run");
  SF_THROW_IF(clips.empty(), "bench accuracy: no motion clip to run on");
  SF_THROW_IF(opt.conditions.empty(), "bench accuracy: no condition (give --noise, --occlusion or end effectors)");
  for (const auto& e : entries) SF_CHECK(e.solver != nullptr);
  torch::NoGradGuard ng;
  const IkSolver& first = *entries[0].solver;
  const auto& body = first.body();
  const std::string layout = first.meta().layout;
  const int64_t S = first.meta().options.num_betas;
  for (const auto& e : entries)
    SF_THROW_IF(e.solver->meta().layout != layout, "bench accuracy: solver '{}' uses layout '{}', the first uses '{}'",
                e.label, e.solver->meta().layout, layout);
  auto rest = rest_joints(body, torch::zeros({1, body.num_betas()}, body.v_template.options()))
                  .squeeze(0).to(torch::kCPU, torch::kFloat);
  torch::manual_seed(opt.seed);
  std::vector<Truth> truth;
  for (const auto& c : clips) truth.push_back(make_truth(body, layout, c, S, opt.frames_per_clip, rest));
  const auto& names = body.keypoint_regressors.at(layout).names;
  auto ee = torch::zeros({static_cast<int64_t>(names.size())}, torch::kBool);
  for (const auto& n : end_effector_keypoints()) {
    auto it = std::find(names.begin(), names.end(), n);
    SF_THROW_IF(it == names.end(), "bench accuracy: layout '{}' has no keypoint '{}' (end effectors)", layout, n);
    ee[it - names.begin()] = true;
  }

  std::vector<AccuracyRow> rows;
  Progress progress("bench accuracy", static_cast<int64_t>(opt.conditions.size() * entries.size()), "runs");
  for (size_t ci = 0; ci < opt.conditions.size(); ++ci) {
    const auto& cond = opt.conditions[ci];
    // Inputs for this condition, the same for every solver.
    std::vector<at::Tensor> inputs, confs;
    double input_err = 0, input_n = 0;
    for (size_t k = 0; k < truth.size(); ++k) {
      torch::manual_seed(opt.seed * 1000003 + ci * 1009 + k);
      const auto& kp = truth[k].keypoints;
      auto vis = torch::rand({kp.size(0), kp.size(1)}) >= cond.occlusion;
      if (cond.end_effectors) vis = vis.logical_and(ee.unsqueeze(0));
      auto noisy = kp + torch::randn_like(kp) * cond.noise_m;
      input_err += ((noisy - kp).norm(2, -1) * vis).sum().item<double>();
      input_n += vis.sum().item<double>();
      inputs.push_back(torch::where(vis.unsqueeze(-1), noisy, torch::full({}, NAN)));
      confs.push_back(vis.to(torch::kFloat));
    }
    for (const auto& e : entries) {
      Sums s;
      for (size_t k = 0; k < truth.size(); ++k) {
        const auto& t = truth[k];
        SolveOptions so = e.options;
        so.vertices = true;
        so.fps = t.fps;
        const auto t0 = std::chrono::steady_clock::now();
        auto r = e.solver->solve(inputs[k], confs[k], layout, so);
        s.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const int64_t F = t.joints.size(0);
        s.mpjpe += mpjpe_per_sample(r.joints, t.joints).sum().item<double>();
        s.pa_mpjpe += pa_mpjpe_per_sample(r.joints, t.joints).sum().item<double>();
        s.mpvpe += point_errors(r.vertices, t.vertices).mean(1).sum().item<double>();
        s.pa_mpvpe += pa_mpjpe_per_sample(r.vertices, t.vertices).sum().item<double>();
        s.pck += F * pck(r.joints, t.joints, 0.150);
        s.auc += F * auc_pck(r.joints, t.joints, 0.150);
        auto g = geodesic_distance(r.rotations, t.rotations);
        s.rot += g.mean(1).sum().item<double>();
        s.body_rot += g.slice(1, 0, 22).mean(1).sum().item<double>();
        s.frames += F;
      }
      AccuracyRow row;
      row.solver = e.label;
      row.condition = cond;
      row.frames = s.frames;
      const double n = std::max<int64_t>(1, s.frames);
      row.mpjpe_mm = 1000 * s.mpjpe / n, row.pa_mpjpe_mm = 1000 * s.pa_mpjpe / n;
      row.mpvpe_mm = 1000 * s.mpvpe / n, row.pa_mpvpe_mm = 1000 * s.pa_mpvpe / n;
      row.pck150 = s.pck / n, row.auc = s.auc / n;
      row.rotation_error_deg = 180 / M_PI * s.rot / n, row.body_rotation_error_deg = 180 / M_PI * s.body_rot / n;
      row.input_mpjpe_mm = input_n > 0 ? 1000 * input_err / input_n : 0;
      row.seconds = s.seconds;
      rows.push_back(row);
      progress.advance(1, fmt::format("{} {} {:.0f} mm {:.0f} %: MPVPE {:.1f} mm", e.label, cond.sweep,
                                      1000 * cond.noise_m, 100 * cond.occlusion, row.mpvpe_mm));
    }
  }
  progress.finish();
  return rows;
}

std::string accuracy_csv(const std::vector<AccuracyRow>& rows) {
  auto quoted = [](const std::string& v) {  // RFC 4180: fields with commas or quotes go in double quotes
    if (v.find_first_of(",\"\n") == std::string::npos) return v;
    std::string q = "\"";
    for (char c : v) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
  };
  std::string s = "solver,sweep,noise_mm,occlusion,end_effectors,frames,mpjpe_mm,pa_mpjpe_mm,mpvpe_mm,pa_mpvpe_mm,"
                  "pck150,auc,rotation_error_deg,body_rotation_error_deg,input_mpjpe_mm,seconds\n";
  for (const auto& r : rows)
    s += fmt::format("{},{},{:g},{:g},{},{},{:.3f},{:.3f},{:.3f},{:.3f},{:.4f},{:.4f},{:.3f},{:.3f},{:.3f},{:.3f}\n",
                     quoted(r.solver), quoted(r.condition.sweep), 1000 * r.condition.noise_m, r.condition.occlusion,
                     r.condition.end_effectors ? 1 : 0, r.frames, r.mpjpe_mm, r.pa_mpjpe_mm, r.mpvpe_mm, r.pa_mpvpe_mm,
                     r.pck150, r.auc, r.rotation_error_deg, r.body_rotation_error_deg, r.input_mpjpe_mm, r.seconds);
  return s;
}

std::string accuracy_markdown(const std::vector<AccuracyRow>& rows) {
  std::string s =
      "| sweep | noise (mm) | occlusion | solver | frames | MPJPE | PA-MPJPE | MPVPE | PA-MPVPE | rot. 52 (deg) | "
      "rot. 22 (deg) | PCK@150 | AUC | input MPJPE | ms/frame |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : rows)
    s += fmt::format("| {} | {:g} | {:.0f} % | {} | {} | {:.1f} | {:.1f} | {:.1f} | {:.1f} | {:.2f} | {:.2f} | {:.3f} | "
                     "{:.3f} | {:.1f} | {:.2f} |\n",
                     r.condition.sweep, 1000 * r.condition.noise_m, 100 * r.condition.occlusion, r.solver, r.frames,
                     r.mpjpe_mm, r.pa_mpjpe_mm, r.mpvpe_mm, r.pa_mpvpe_mm, r.rotation_error_deg,
                     r.body_rotation_error_deg, r.pck150, r.auc, r.input_mpjpe_mm,
                     1000 * r.seconds / std::max<int64_t>(1, r.frames));
  const auto solvers = solver_order(rows);
  if (solvers.size() < 2) return s;
  double max_noise = 0;
  for (const auto& r : rows)
    if (r.condition.sweep == "noise") max_noise = std::max(max_noise, r.condition.noise_m);
  std::map<std::string, double> total_s, total_f;
  for (const auto& r : rows) total_s[r.solver] += r.seconds, total_f[r.solver] += r.frames;
  const auto& base = solvers[0];
  s += fmt::format("\n| {} against | MPJPE ratio at {:g} mm noise | MPVPE ratio there | MPJPE ratio at 20 % occlusion | "
                   "MPVPE ratio there | time ratio (other / {}) |\n|---|---|---|---|---|---|\n",
                   base, 1000 * max_noise, base);
  auto ratio = [&](const AccuracyRow* a, const AccuracyRow* b, bool vertices) {
    if (!a || !b) return std::string("-");
    return fmt::format("{:.2f}", vertices ? a->mpvpe_mm / b->mpvpe_mm : a->mpjpe_mm / b->mpjpe_mm);
  };
  for (size_t i = 1; i < solvers.size(); ++i) {
    const auto& o = solvers[i];
    auto bn = find_row(rows, base, "noise", max_noise, 0), on = find_row(rows, o, "noise", max_noise, 0);
    auto bo = find_row(rows, base, "occlusion", 0, 0.2), oo = find_row(rows, o, "occlusion", 0, 0.2);
    const double speed = (total_s[o] / std::max(1.0, total_f[o])) / std::max(1e-12, total_s[base] / std::max(1.0, total_f[base]));
    s += fmt::format("| {} | {} | {} | {} | {} | {:.0f}x |\n", o, ratio(bn, on, false), ratio(bn, on, true),
                     ratio(bo, oo, false), ratio(bo, oo, true), speed);
  }
  return s;
}

std::vector<std::string> write_accuracy_plots(const std::vector<AccuracyRow>& rows, const std::string& prefix) {
  const auto solvers = solver_order(rows);
  std::vector<std::string> written;
  for (bool vertices : {false, true}) {
    const std::string metric = vertices ? "MPVPE (mm)" : "MPJPE (mm)";
    auto value = [&](const AccuracyRow& r) { return vertices ? r.mpvpe_mm : r.mpjpe_mm; };
    std::vector<LinePlot> plots;
    for (const std::string sweep : {"noise", "occlusion"}) {
      LinePlot p;
      p.title = metric.substr(0, 5) + (sweep == "noise" ? " against noise" : " against occlusion");
      p.x_label = sweep == "noise" ? "noise sigma (mm)" : "occlusion (%)";
      p.y_label = metric;
      for (const auto& name : solvers) {
        PlotSeries ps;
        ps.label = name;
        for (const auto& r : rows)
          if (r.solver == name && r.condition.sweep == sweep) {
            ps.x.push_back(sweep == "noise" ? 1000 * r.condition.noise_m : 100 * r.condition.occlusion);
            ps.y.push_back(value(r));
          }
        if (!ps.x.empty()) p.series.push_back(ps);
      }
      if (sweep == "noise" && !vertices && !p.series.empty()) {  // the input's own error ("GT noise")
        PlotSeries in;
        in.label = "input keypoints";
        in.color = {120, 120, 120};
        for (const auto& r : rows)
          if (r.solver == solvers[0] && r.condition.sweep == "noise")
            in.x.push_back(1000 * r.condition.noise_m), in.y.push_back(r.input_mpjpe_mm);
        p.series.push_back(in);
      }
      if (!p.series.empty()) plots.push_back(p);
    }
    if (plots.empty()) continue;
    const std::string path = prefix + (vertices ? "_mpvpe.png" : "_mpjpe.png");
    write_png(render_line_plots(plots, 640, 420), path);
    written.push_back(path);
  }
  return written;
}

}  // namespace skelformer
