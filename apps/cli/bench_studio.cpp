// `skelformer bench studio`: held-out mocap clips rendered by a ring of calibrated cameras, captured from the
// images as `capture` runs, and compared with the truth (pipeline/studio_benchmark.h). Writes studio.md,
// studio.csv and studio_keypoints.png into --out, and every clip's studio and capture folders under it.
#include "bench_studio.h"

#include <torch/torch.h>

#include <filesystem>

#include "command.h"
#include "fit_flags.h"
#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/log.h"
#include "skelformer/detect/wholebody_detector.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/ik/weights.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/pipeline/studio_benchmark.h"
#include "skelformer/train/pose_data.h"

namespace skelformer::cli {
namespace fs = std::filesystem;

void add_studio_options(CLI::App* s, StudioArgs& a) {
  s->add_option("--data", a.data, "mocap: AMASS-layout .npz or .bvh files or folders")->required();
  s->add_option("--clips", a.clips, "clip names or patterns, comma-separated (default: the training's held-out clips)")
      ->delimiter(',');
  s->add_option("--max-clips", a.max_clips, "clips at most, evenly spaced over the matching files")
      ->check(CLI::PositiveNumber)->capture_default_str();
  s->add_option("--frames", a.frames, "consecutive frames per clip, from its middle, at 30 fps")
      ->check(CLI::PositiveNumber)->capture_default_str();
  s->add_option("--cameras", a.cameras, "cameras on the ring")->check(CLI::Range(2, 64))->capture_default_str();
  s->add_option("--resolution", a.resolution, "image size WIDTHxHEIGHT")->capture_default_str();
  s->add_option("--distance", a.distance, "ring radius (m)")->capture_default_str();
  s->add_option("--shape", a.shape, "the rendered bodies' betas: random (N(0, 1), seeded per clip) or zero")
      ->check(CLI::IsMember({"random", "zero"}))->capture_default_str();
  a.model = DetectorOptions{}.pose_model;
  s->add_option("--model", a.model, "pose landmark model")->check(CLI::IsMember({"lite", "full", "heavy"}))
      ->capture_default_str();
  s->add_option("--models", a.models, "detector model directory (default: $SKELFORMER_MODELS, else <source>/models)");
  a.fit.add_to(s);
  s->add_option("--weights", a.weights, "IK weights (default: $SKELFORMER_WEIGHTS, else the shipped weights)");
  s->add_option("--body", a.body_name, "body model of the studio and the capture: 'default' or an npz")
      ->capture_default_str();
  s->add_option("--seed", a.seed, "random seed (shapes, person colours)")->capture_default_str();
  s->add_flag("--keep-images", a.keep_images, "keep the rendered image folders");
  s->add_option("--out", a.out, "output folder (must not exist): studio.md, studio.csv, studio_keypoints.png, "
                "<clip>/studio, <clip>/capture")->required();
}

std::vector<std::string> pick_clip_files(const std::vector<std::string>& data, const std::vector<std::string>& patterns,
                                         int64_t max_clips, const std::string& command) {
  std::vector<std::string> files;
  for (const auto& d : data)
    for (const auto& f : motion_files(d))
      if (patterns.empty() || clip_matches(fs::path(f).stem().string(), patterns)) files.push_back(f);
  SF_THROW_IF(files.empty(), "{}: no motion file under --data {} matches --clips {}", command, fmt::join(data, " "),
              patterns.empty() ? std::string("(all)") : fmt::format("{}", fmt::join(patterns, ",")));
  const int64_t n = static_cast<int64_t>(files.size()), m = max_clips > 0 ? std::min(max_clips, n) : n;
  std::vector<std::string> pick;
  for (int64_t i = 0; i < m; ++i) pick.push_back(files[(i * n) / m]);
  return pick;
}

namespace {

// The chosen clips as motions of `frames` frames from their middle.
std::vector<std::pair<std::string, MotionSequence>> read_studio_clips(const StudioArgs& a, const BodyModel& body) {
  const auto files = pick_clip_files(a.data, a.clips.empty() ? default_validation_clips() : a.clips, a.max_clips,
                                     "bench studio");
  std::vector<std::pair<std::string, MotionSequence>> out;
  for (size_t i = 0; i < files.size(); ++i) {
    const PoseClip c = read_pose_clip(files[i], body, 30.0);
    const int64_t F = c.rotations.size(0), len = std::min(a.frames, F), start = (F - len) / 2;
    MotionSequence s;
    s.poses = matrix_to_axis_angle(c.rotations.slice(0, start, start + len)).reshape({len, -1}).to(torch::kDouble);
    s.trans = c.trans.slice(0, start, start + len).to(torch::kDouble);
    s.fps = c.fps > 0 ? c.fps : 30.0;
    auto gen = at::make_generator<at::CPUGeneratorImpl>(a.seed + 7919 * static_cast<uint64_t>(i));
    s.betas = a.shape == "random" ? at::randn({body.num_betas()}, gen, torch::kDouble) : torch::zeros({body.num_betas()}, torch::kDouble);
    out.emplace_back(c.name, std::move(s));
  }
  return out;
}

}  // namespace

int run_studio(const StudioArgs& a) {
  SF_THROW_IF(fs::exists(a.out), "bench studio: {} exists; remove it or choose another --out", a.out);
  int w = 0, h = 0;
  char x = 0;
  SF_THROW_IF(std::sscanf(a.resolution.c_str(), "%d%c%d", &w, &x, &h) != 3 || x != 'x' || w < 64 || h < 64,
              "bench studio: --resolution '{}' (expected WIDTHxHEIGHT, e.g. 1920x1080)", a.resolution);
  const BodyModel body = load_body_model(a.body_name);
  auto clips = read_studio_clips(a, body);
  StudioBenchmarkOptions o;
  o.studio.rig.cameras = a.cameras;
  o.studio.rig.distance = a.distance;
  o.studio.rig.width = w;
  o.studio.rig.height_px = h;
  o.studio.seed = a.seed;
  o.studio.rig.validate();
  o.capture.detector.models_dir = resolve_models_dir(a.models, std::string(SKELFORMER_SOURCE_DIR) + "/models");
  o.capture.detector.pose_model = a.model;
  o.capture.weights_path = resolve_weights_path(a.weights, SKELFORMER_SOURCE_DIR);
  o.capture.body = a.body_name;
  a.fit.apply(o.capture.solve);
  o.work_dir = a.out;
  o.keep_images = a.keep_images;
  std::vector<StudioBenchmarkResult> results;
  for (size_t i = 0; i < clips.size(); ++i) {
    log_info(fmt::format("bench studio: clip {} of {}: {} ({} frames)", i + 1, clips.size(), clips[i].first,
                         clips[i].second.num_frames()));
    results.push_back(run_studio_benchmark(body, clips[i].second, clips[i].first, o));
  }
  const std::string title = fmt::format("Capture against a synthetic studio: {} cameras at {}, detector {}, body {}",
                                        a.cameras, a.resolution, a.model, a.body_name);
  const std::string md = studio_benchmark_markdown(results, title);
  write_file_atomic(a.out + "/studio.md", md);
  write_file_atomic(a.out + "/studio.csv", studio_benchmark_csv(results));
  write_studio_benchmark_plot(results.size() > 1 ? mean_studio_result(results) : results[0],
                              a.out + "/studio_keypoints.png");
  std::printf("%s\nwrote %s/studio.md, studio.csv, studio_keypoints.png\n", md.c_str(), a.out.c_str());
  return 0;
}

}  // namespace skelformer::cli
