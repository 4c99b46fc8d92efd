// skelformer bench ik: throughput of the skeletal transformer presets (inference frames/s, training samples/s).
// skelformer bench accuracy: the paper's robustness protocol for the solvers on AMASS-layout motion
// (train/accuracy_benchmark.h): Markdown and CSV tables and Fig. 5-style PNGs. skelformer bench speed: every
// solver's frames/s at batch 1 and 1024, the capture pipeline's ms per 4-camera frame per stage on the demo
// capture, and training samples/s, with their ratios.
#include <torch/torch.h>

#include <unistd.h>

#include <filesystem>
#include <map>

#include "bench_studio.h"
#include "command.h"
#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/log.h"
#include "skelformer/detect/wholebody_detector.h"
#include "skelformer/fit/pose_gmm.h"
#include "skelformer/runtime/skelformer_options.h"
#include "skelformer/ik/weights.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/pipeline/capture.h"
#include "skelformer/train/accuracy_benchmark.h"
#include "skelformer/train/ik_benchmark.h"

namespace skelformer::cli {
namespace {
namespace fs = std::filesystem;

struct AccuracyArgs {
  std::vector<std::string> data, clips, solvers = SolveOptions::solvers(), ablation_weights;
  std::string weights, prior, out, body_name = "default";
  std::vector<double> noise_mm = {0, 5, 10, 15, 20, 30, 40, 50}, occlusion = {0, 0.1, 0.2, 0.3, 0.4, 0.5};
  bool no_end_effectors = false, no_mirror_ablation = false;
  int64_t max_clips = 8, frames = 100;
  int optim_iterations = OptimFitOptions{}.iterations;
  int64_t optim_batch = OptimFitOptions{}.batch;
  uint64_t seed = 1;
};

// Up to `max_clips` clips, evenly spaced over the files of every --data path that match --clips.
std::vector<PoseClip> read_bench_clips(const AccuracyArgs& a, const BodyModel& body) {
  std::vector<PoseClip> clips;
  for (const auto& f : pick_clip_files(a.data, a.clips, a.max_clips, "bench accuracy"))
    clips.push_back(read_pose_clip(f, body, 30.0));
  return clips;
}

int run_accuracy(const AccuracyArgs& a) {
  SF_THROW_IF(a.frames < 0, "bench accuracy: --frames must be >= 0, got {}", a.frames);
  auto body = load_body_model(a.body_name);
  auto clips = read_bench_clips(a, body);
  int64_t frames = 0;
  for (const auto& c : clips) frames += a.frames > 0 ? std::min<int64_t>(a.frames, c.rotations.size(0)) : c.rotations.size(0);
  const std::string wpath = resolve_weights_path(a.weights, SKELFORMER_SOURCE_DIR);
  std::vector<std::unique_ptr<IkSolver>> solvers;
  solvers.push_back(std::make_unique<IkSolver>(load_skelformer_weights(wpath), body, wpath));
  PoseGmm prior;
  bool need_prior = false;
  for (const auto& s : a.solvers) need_prior |= s != "transformer";
  if (need_prior) prior = read_pose_gmm(resolve_pose_prior_path(a.prior, SKELFORMER_SOURCE_DIR));
  std::vector<AccuracyEntry> entries;
  for (const auto& s : a.solvers) {
    AccuracyEntry e;
    e.label = s;
    e.solver = solvers[0].get();
    e.options.solver = s;
    e.options.optim.iterations = a.optim_iterations;
    e.options.optim.batch = a.optim_batch;
    if (s != "transformer") e.options.pose_prior_gmm = &prior;
    e.options.validate();
    entries.push_back(e);
  }
  if (!a.no_mirror_ablation) {
    AccuracyEntry e;
    e.label = "transformer without mirror test";
    e.solver = solvers[0].get();
    e.options.mirror_test = false;
    entries.push_back(e);
  }
  for (const auto& w : a.ablation_weights) {  // other configs (attention distance, 6D, normalisation) as weights
    solvers.push_back(std::make_unique<IkSolver>(load_skelformer_weights(w), body, w));
    AccuracyEntry e;
    e.label = "transformer " + fs::path(w).stem().string();
    e.solver = solvers.back().get();
    entries.push_back(e);
  }
  AccuracyBenchOptions o;
  o.conditions = accuracy_conditions(a.noise_mm, a.occlusion, !a.no_end_effectors);
  o.frames_per_clip = a.frames;
  o.seed = a.seed;
  log_info(fmt::format("bench accuracy: {} clips, {} frames, {} conditions, {} solvers ({}), weights {}", clips.size(),
                       frames, o.conditions.size(), entries.size(), fmt::join(a.solvers, ", "), wpath));
  auto rows = run_accuracy_benchmark(entries, clips, o);
  fs::create_directories(a.out);
  std::string md = fmt::format("# Accuracy benchmark\n\n{} clips from {} ({} frames per condition), weights {}.\n\n",
                               clips.size(), fmt::join(a.data, ", "), frames, fs::path(wpath).filename().string()) +
                   accuracy_markdown(rows);
  write_file_atomic(a.out + "/accuracy.md", md);
  write_file_atomic(a.out + "/accuracy.csv", accuracy_csv(rows));
  auto pngs = write_accuracy_plots(rows, a.out + "/accuracy");
  std::printf("%s\n", md.c_str());
  log_info(fmt::format("bench accuracy: wrote {0}/accuracy.md, {0}/accuracy.csv, {1}", a.out, fmt::join(pngs, ", ")));
  return 0;
}


struct SpeedArgs {
  std::vector<std::string> solvers = SolveOptions::solvers();
  std::vector<int64_t> batches = {1, 1024};
  std::string weights, prior, models, out, body_name = "default";
  std::string data = std::string(SKELFORMER_SOURCE_DIR) + "/data/demo";
  int64_t capture_frames = 30, train_batch = 256;
  int train_iterations = 5;
  bool no_train = false;
};

int run_speed(const SpeedArgs& a) {
  auto body = load_body_model(a.body_name);
  const std::string wpath = resolve_weights_path(a.weights, SKELFORMER_SOURCE_DIR);
  auto weights = load_skelformer_weights(wpath);
  const auto net_options = weights.meta.options;
  const std::string layout = weights.meta.layout;
  IkSolver solver(std::move(weights), body, wpath);
  PoseGmm prior;
  bool need_prior = false;
  for (const auto& s : a.solvers) need_prior |= s != "transformer";
  if (need_prior) prior = read_pose_gmm(resolve_pose_prior_path(a.prior, SKELFORMER_SOURCE_DIR));
  std::string md = fmt::format("# Speed benchmark\n\n{} thread(s), weights {}.\n\n| solver | batch (frames per call) | "
                               "frames/s | ms per call | calls | transformer's frames/s over this |\n|---|---|---|---|---|---|\n",
                               at::get_num_threads(), fs::path(wpath).filename().string());
  std::map<int64_t, double> transformer_fps;
  for (const auto& name : a.solvers) {
    SolveOptions so;
    so.solver = name;
    if (name != "transformer") so.pose_prior_gmm = &prior;
    so.validate();
    for (auto b : a.batches) {
      SF_THROW_IF(b < 1, "bench speed: --batch values must be >= 1, got {}", b);
      log_info(fmt::format("bench speed: {} at batch {}", name, b));
      auto r = measure_solver(solver, so, b, name == "transformer" ? 0 : 1);
      if (name == "transformer") transformer_fps[b] = r.frames_per_second;
      const std::string ratio = transformer_fps.count(b) ? fmt::format("{:.1f}x", transformer_fps[b] / r.frames_per_second) : "-";
      md += fmt::format("| {} | {} | {:.1f} | {:.1f} | {} | {} |\n", name, b, r.frames_per_second, r.ms_per_call, r.calls, ratio);
    }
  }
  if (a.capture_frames > 0) {
    const fs::path d(a.data);
    CaptureOptions o;
    o.calibration = (d / "Calib_qualisys.toml").string();
    for (int c = 1; c <= 4; ++c) o.videos.push_back((d / ("cam0" + std::to_string(c) + ".mp4")).string());
    for (const auto& f : o.videos)
      SF_THROW_IF(!fs::is_regular_file(f), "bench speed: the demo capture's video {} is missing (--data; "
                  "--capture-frames 0 skips the pipeline)", f);
    const fs::path tmp = fs::temp_directory_path() / fmt::format("skelformer_bench_speed_{}", ::getpid());
    o.out_dir = tmp.string();
    o.max_frames = a.capture_frames;
    o.overlay.every = 0;
    o.openpose_json = false;
    o.detector.models_dir = resolve_models_dir(a.models, std::string(SKELFORMER_SOURCE_DIR) + "/models");
    o.weights_path = wpath;
    log_info(fmt::format("bench speed: the capture pipeline on {} frames of {}", a.capture_frames, a.data));
    CaptureSummary cs;
    try {
      cs = run_capture(o);
    } catch (...) {
      fs::remove_all(tmp);
      throw;
    }
    fs::remove_all(tmp);
    double total = 0;
    for (const auto& st : cs.stages) total += st.ran ? st.seconds : 0;
    md += fmt::format("\nCapture pipeline, {} frames of {} cameras ({}):\n\n| stage | ms per frame | share |\n|---|---|---|\n",
                      cs.frames, cs.cameras, fs::path(a.data).filename().string());
    for (const auto& st : cs.stages)
      if (st.ran)
        md += fmt::format("| {} | {:.1f} | {:.0f} % |\n", st.stage, 1000 * st.seconds / std::max<int64_t>(1, cs.frames),
                          100 * st.seconds / std::max(1e-9, total));
    md += fmt::format("| total | {:.1f} | 100 % |\n", 1000 * total / std::max<int64_t>(1, cs.frames));
  }
  if (!a.no_train) {
    log_info("bench speed: training");
    const double sps = measure_training(net_options, body, layout, a.train_batch, a.train_iterations);
    md += fmt::format("\nTraining (batch {}, the shipped network's options): {:.0f} samples/s\n", a.train_batch, sps);
  }
  std::printf("%s", md.c_str());
  if (!a.out.empty()) write_file_atomic(a.out, md);
  return 0;
}

int run_bench(const std::vector<std::string>& args) {
  CLI::App app{"Benchmarks"};
  app.require_subcommand(1);
  auto* ik = app.add_subcommand("ik", "skeletal transformer: frames/s at batch 1 and 1024, training samples/s");
  std::vector<std::string> configs = {"cpu", "paper"};
  std::vector<int64_t> batches = {1, 1024};
  int repeats = 0, train_iterations = 5;
  int64_t train_batch = 256;
  bool mirror = false, no_train = false;
  std::string profile;
  std::string body_name = "default", layout = "wholebody65";
  ik->add_option("--config", configs, "presets or JSON config files (default: cpu paper)");
  ik->add_option("--batch", batches, "inference batch sizes (default: 1 1024)");
  ik->add_option("--repeats", repeats, "timed calls per batch size (0 = about 2 s worth)")->capture_default_str();
  ik->add_flag("--mirror", mirror, "include the mirror test (two passes + averaging), as `solve` does by default");
  ik->add_option("--train-batch", train_batch, "training batch size")->capture_default_str();
  ik->add_option("--train-iterations", train_iterations, "timed training iterations")->capture_default_str();
  ik->add_flag("--no-train", no_train, "skip the training measurement");
  ik->add_option("--profile", profile, "write a Chrome trace of the timed inference calls (about://tracing)");
  ik->add_option("--body", body_name, "body model for training")->capture_default_str();
  AccuracyArgs acc;
  auto* accuracy = app.add_subcommand("accuracy", "the paper's noise / occlusion protocol for the solvers on AMASS-layout motion "
                                      "(Markdown, CSV, PNG)");
  accuracy->add_option("--data", acc.data, "AMASS-layout .npz (or .bvh) files or folders")->required();
  accuracy->add_option("--clips", acc.clips, "clip names or patterns to use, comma-separated (default: all)")
      ->delimiter(',');
  accuracy->add_option("--max-clips", acc.max_clips, "clips at most, evenly spaced over the files (0 = all)")
      ->capture_default_str();
  accuracy->add_option("--frames", acc.frames, "consecutive frames per clip, from its middle (0 = all)")
      ->capture_default_str();
  accuracy->add_option("--solver", acc.solvers, "solvers (default: transformer optim optim-temporal transformer+refine)");
  accuracy->add_option("--weights", acc.weights, "IK weights (default: $SKELFORMER_WEIGHTS, else the shipped weights)");
  accuracy->add_option("--ablation-weights", acc.ablation_weights,
                       "more weights files (trained from other configs), each run as a transformer of its own");
  accuracy->add_flag("--no-mirror-ablation", acc.no_mirror_ablation, "skip the transformer without the mirror test");
  accuracy->add_option("--prior", acc.prior, "the optimisation solvers' pose prior (default: the shipped one)");
  accuracy->add_option("--noise", acc.noise_mm, "noise sigmas of the noise sweep (mm)")->delimiter(',');
  accuracy->add_option("--occlusion", acc.occlusion, "occlusion rates of the occlusion sweep (0-1)")->delimiter(',');
  accuracy->add_flag("--no-end-effectors", acc.no_end_effectors, "skip the 7-keypoint condition");
  accuracy->add_option("--optim-iterations", acc.optim_iterations, "L-BFGS iterations per stage of the optimisation solvers")
      ->capture_default_str();
  accuracy->add_option("--optim-batch", acc.optim_batch, "frames per L-BFGS problem of the optimisation solvers")
      ->capture_default_str();
  accuracy->add_option("--body", acc.body_name, "body model")->capture_default_str();
  accuracy->add_option("--seed", acc.seed, "random seed")->capture_default_str();
  accuracy->add_option("--out", acc.out, "output folder (accuracy.md, accuracy.csv, accuracy_mpjpe.png, accuracy_mpvpe.png)")
      ->required();
  SpeedArgs sp;
  auto* speed = app.add_subcommand("speed", "frames/s of every solver at batch 1 and 1024, the capture pipeline's ms per "
                                   "frame per stage, training samples/s");
  speed->add_option("--solver", sp.solvers, "solvers (default: all four)");
  speed->add_option("--batch", sp.batches, "frames per solve call (default: 1 1024)");
  speed->add_option("--weights", sp.weights, "IK weights (default: the shipped ones)");
  speed->add_option("--prior", sp.prior, "the optimisation solvers' pose prior (default: the shipped one)");
  speed->add_option("--data", sp.data, "the capture for the pipeline timing (cam01..04.mp4, Calib_qualisys.toml)")
      ->capture_default_str();
  speed->add_option("--models", sp.models, "detector model directory (default: $SKELFORMER_MODELS, else <source>/models)");
  speed->add_option("--capture-frames", sp.capture_frames, "video frames for the pipeline timing (0 = skip)")
      ->capture_default_str();
  speed->add_option("--train-batch", sp.train_batch, "training batch size")->capture_default_str();
  speed->add_option("--train-iterations", sp.train_iterations, "timed training iterations")->capture_default_str();
  speed->add_flag("--no-train", sp.no_train, "skip the training measurement");
  speed->add_option("--body", sp.body_name, "body model")->capture_default_str();
  speed->add_option("--out", sp.out, "also write the tables to this Markdown file");
  StudioArgs st;
  auto* studio = app.add_subcommand("studio", "the capture end to end on held-out mocap rendered by a synthetic studio, "
                                    "against the truth (Markdown, CSV, PNG)");
  add_studio_options(studio, st);
  if (int rc = parse_args(app, args); rc >= 0) return rc;
  if (accuracy->parsed()) return run_accuracy(acc);
  if (studio->parsed()) return run_studio(st);
  if (speed->parsed()) return run_speed(sp);
  std::printf("threads: %d\n", at::get_num_threads());
  for (const auto& c : configs) {
    auto o = load_skelformer_options(c);
    for (auto b : batches) {
      int n = repeats;
      if (n <= 0) {  // calibrate to ~2 s
        auto probe = measure_inference(o, b, 1, mirror);
        n = std::max(1, static_cast<int>(2000.0 / std::max(probe.ms_per_call, 1e-3)));
      }
      auto r = measure_inference(o, b, n, mirror, profile.empty() ? "" : profile + "." + std::to_string(b) + ".json");
      std::printf("%-6s params %.3f M  MACs/frame %.1f M  batch %5lld%s: %10.0f frames/s  (%.2f ms per call, %d calls)\n",
                  c.c_str(), r.parameters / 1e6, r.macs_per_frame / 1e6, static_cast<long long>(b),
                  mirror ? " +mirror" : "", r.frames_per_second, r.ms_per_call, n);
      std::fflush(stdout);
    }
    if (!no_train) {
      auto body = load_body_model(body_name);
      double sps = measure_training(o, body, layout, train_batch, train_iterations);
      std::printf("%-6s training (batch %lld, FK + augmentation + backward + AdamW): %.0f samples/s\n", c.c_str(),
                  static_cast<long long>(train_batch), sps);
      std::fflush(stdout);
    }
  }
  return 0;
}

}  // namespace
SF_REGISTER_COMMAND("bench", "benchmarks (ik: network throughput; accuracy: noise / occlusion protocol; speed: solvers, "
                    "pipeline, training; studio: the capture against a synthetic studio's truth)",
                    run_bench);
}  // namespace skelformer::cli
