// skelformer data bvh2amass: retarget BVH clips (CMU 31-joint skeleton) onto the body's SMPL+H skeleton and write
// AMASS npz sequences. skelformer data refit: re-express motion clips in the pose convention of an IK network
// trained on SMPL fits (ik/motion_refit.h) and write them as AMASS npz, with a per-joint report. skelformer data
// pose-prior: fit the optimisation solvers' Gaussian-mixture pose prior (fit/pose_gmm.h) on training poses.
//
// Batches (bvh2amass into a folder, refit) are all or nothing: the clips are written into "<out>.partial" and moved
// into the output folder only when every clip has been converted, so a clip that fails leaves the output folder as
// it was (no half batch; the partial folder is removed). Rerunning a batch overwrites the clips of the same name.
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>

#include <nlohmann/json.hpp>

#include "command.h"
#include "skelformer/body/family_skeleton.h"
#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/log.h"
#include "skelformer/fit/pose_gmm.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/ik/solver.h"
#include "skelformer/ik/weights.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/io/bvh_io.h"
#include "skelformer/io/motion_io.h"
#include "skelformer/train/bvh_retarget.h"
#include "skelformer/train/motion_refit.h"
#include "skelformer/train/pose_data.h"

namespace skelformer::cli {
namespace {
namespace fs = std::filesystem;

struct DataArgs {
  std::vector<std::string> inputs;
  std::string out, body_name = "default", weights;
  double scale = 0, fps = 0;
  bool keep_first = false;
  int pose_iterations = 4;
  // pose-prior
  std::vector<double> data_weights;
  std::vector<std::string> validation_clips;
  GmmFitOptions gmm;
  int64_t samples = 200000;
};

// The output folder of a batch, staged: files go into "<out>.partial" (path()); commit() moves them into <out>
// (made when missing); without commit() the partial folder is removed.
class StagedFolder {
 public:
  StagedFolder(std::string out, const char* command)
      : out_(without_trailing_slash(std::move(out))), partial_(out_ + ".partial") {
    std::error_code ec;
    fs::remove_all(partial_, ec);  // a previous run's leftovers
    ec.clear();
    fs::create_directories(partial_, ec);
    SF_THROW_IF(ec || !fs::is_directory(partial_), "{} --out {}: cannot create the output folder ({}: {})", command,
                out_, partial_, ec ? ec.message() : std::string("exists and is not a folder"));
  }
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;
  ~StagedFolder() {
    std::error_code ec;
    if (!committed_) fs::remove_all(partial_, ec);
  }
  std::string path(const std::string& name) const { return (fs::path(partial_) / name).string(); }
  void commit() {
    std::error_code ec;
    fs::create_directories(out_, ec);
    SF_THROW_IF(ec || !fs::is_directory(out_), "{}: cannot create the output folder ({})", out_,
                ec ? ec.message() : std::string("exists and is not a folder"));
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(partial_)) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      fs::rename(f, fs::path(out_) / f.filename(), ec);
      SF_THROW_IF(ec, "{}: cannot move {} into the output folder ({})", out_, f.string(), ec.message());
    }
    fs::remove(partial_, ec);
    committed_ = true;
  }

 private:
  static std::string without_trailing_slash(std::string s) {
    while (s.size() > 1 && s.back() == '/') s.pop_back();
    return s;
  }
  std::string out_, partial_;
  bool committed_ = false;
};

std::string join_paths(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

int run_pose_prior(const DataArgs& a) {
  auto body = load_body_model(a.body_name);
  PoseDataOptions pd;
  pd.source_weights = a.data_weights;
  pd.validation_clips = a.validation_clips;
  pd.max_validation_frames = 20000;
  auto data = load_pose_data(a.inputs, body, pd);
  SF_THROW_IF(a.samples < 1, "data pose-prior: --samples must be >= 1, got {}", a.samples);
  torch::manual_seed(a.gmm.seed);
  auto idx = draw_training_frames(data, a.samples);
  PoseGmm probe;  // only for features(): joints 1-21
  auto x = probe.features(data.train.index_select(0, idx)).to(torch::kDouble);
  log_info(fmt::format("data pose-prior: {} training poses drawn from {} frames of {} source(s) (mirrored copies "
                       "included), {} components", x.size(0), data.train.size(0), a.inputs.size(), a.gmm.components));
  auto gmm = fit_pose_gmm(x, a.gmm);
  for (const auto& in : a.inputs) gmm.sources.push_back(fs::path(in).filename().string());
  const double ll_train = mean_log_likelihood(gmm, x);
  std::string held;
  if (!data.validation.empty()) {
    std::vector<at::Tensor> v;
    for (const auto& c : data.validation) v.push_back(c.rotations);
    auto xv = probe.features(torch::cat(v)).to(torch::kDouble);
    held = fmt::format(", held-out {:.2f} ({} frames of {} clips)", mean_log_likelihood(gmm, xv), xv.size(0),
                       data.validation.size());
  }
  write_pose_gmm(a.out, gmm);
  log_info(fmt::format("data pose-prior: wrote {}: mean log-likelihood per pose: training {:.2f}{}", a.out, ll_train,
                       held));
  return 0;
}

int run_bvh2amass(const DataArgs& a) {
  const auto& inputs = a.inputs;
  const auto& out = a.out;
  std::vector<std::string> files;
  for (const auto& p : inputs) {
    SF_THROW_IF(!fs::exists(p), "bvh2amass: '{}' does not exist", p);
    if (fs::is_directory(p)) {
      for (const auto& e : fs::directory_iterator(p))
        if (e.path().extension() == ".bvh") files.push_back(e.path().string());
    } else {
      files.push_back(p);
    }
  }
  std::sort(files.begin(), files.end());
  SF_THROW_IF(files.empty(), "bvh2amass: {}: no .bvh files (expected BVH clips or folders of them)", join_paths(inputs));
  const bool to_folder = files.size() > 1 || fs::is_directory(out);
  std::optional<StagedFolder> staged;
  if (to_folder) staged.emplace(out, "bvh2amass");
  auto body = load_body_model(a.body_name);
  Progress progress("bvh2amass", static_cast<int64_t>(files.size()), "clips");
  for (const auto& f : files) {
    auto bvh = read_bvh(f);
    RetargetOptions ro;
    ro.scale = a.scale;
    ro.first = a.keep_first || bvh.num_frames < 2 ? 0 : 1;
    ro.step = a.fps > 0 ? std::max<int64_t>(1, std::llround(bvh.fps() / a.fps)) : 1;
    auto m = retarget_bvh(bvh, body, ro, f);
    MotionSequence seq;
    seq.poses = matrix_to_axis_angle(m.rotations).reshape({m.rotations.size(0), -1});
    seq.trans = m.trans;
    seq.betas = torch::zeros({body.num_betas()}, torch::kDouble);
    seq.fps = m.fps;
    seq.gender = "neutral";
    seq.has_finger_poses = false;  // BVH has no finger motion: written without pose_hand
    const std::string dst = to_folder ? staged->path(fs::path(f).stem().string() + ".npz") : out;
    write_amass_npz(dst, seq);
    progress.advance();
  }
  if (staged) staged->commit();
  progress.finish();
  log_info(fmt::format("bvh2amass: wrote {} sequence(s) (fingers at rest: BVH has none)", files.size()));
  return 0;
}

int run_refit(const DataArgs& a) {
  std::vector<std::string> files;
  for (const auto& p : a.inputs)
    for (auto& f : motion_files(p)) files.push_back(std::move(f));
  SF_THROW_IF(files.empty(), "refit: {}: no .bvh / .npz files (expected motion clips or folders of them)",
              join_paths(a.inputs));
  SF_THROW_IF(fs::exists(a.out) && !fs::is_directory(a.out), "refit: --out '{}' exists and is not a folder", a.out);
  StagedFolder staged(a.out, "refit");
  auto body = load_body_model(a.body_name);
  const std::string wpath = resolve_weights_path(a.weights, SKELFORMER_SOURCE_DIR);
  IkSolver solver(load_skelformer_weights(wpath), body, wpath);
  RefitOptions ro;
  ro.pose_iterations = a.pose_iterations;
  const int64_t J = 52;
  auto change_sum = torch::zeros({J}, torch::kDouble);
  std::vector<float> errors;
  nlohmann::json clips = nlohmann::json::array();
  int64_t frames = 0;
  Progress progress("refit", static_cast<int64_t>(files.size()), "clips");
  for (const auto& f : files) {
    auto clip = read_pose_clip(f, body, a.fps);
    auto r = refit_clip(solver, clip, ro);
    MotionSequence seq;
    const int64_t F = r.rotations.size(0);
    seq.poses = matrix_to_axis_angle(r.rotations.to(torch::kDouble)).reshape({F, -1});
    seq.trans = r.trans.to(torch::kDouble);
    seq.betas = r.betas.to(torch::kDouble);
    seq.fps = clip.fps;
    seq.gender = "neutral";
    seq.has_finger_poses = clip.has_hands;
    write_amass_npz(staged.path(clip.name + ".npz"), seq);
    change_sum += r.joint_change.to(torch::kDouble).sum(0);
    auto e = r.keypoint_error.contiguous();
    errors.insert(errors.end(), e.data_ptr<float>(), e.data_ptr<float>() + e.numel());
    frames += F;
    clips.push_back({{"clip", clip.name}, {"frames", F}, {"keypoint_error_mm", 1000.0 * e.mean().item<double>()},
                     {"body_change_deg", 180.0 / M_PI * r.joint_change.slice(1, 0, 22).mean().item<double>()}});
    progress.advance(1, fmt::format("{} frames", frames));
  }
  progress.finish();
  auto err = torch::tensor(errors).to(torch::kDouble) * 1000.0;
  auto per_joint = (change_sum * (180.0 / M_PI / frames)).contiguous();
  const auto names = family_joint_names(body.family);
  nlohmann::json joints = nlohmann::json::object();
  std::string table;
  for (int64_t j = 0; j < J; ++j) {
    joints[names[j]] = per_joint[j].item<double>();
    if (j < 22) table += fmt::format("  {:<16s} {:6.2f}\n", names[j], per_joint[j].item<double>());
  }
  const double median = err.median().item<double>();
  const double p95 = err.quantile(0.95).item<double>();
  nlohmann::json summary = {{"weights", wpath},
                            {"frames", frames},
                            {"keypoint_error_mm", {{"mean", err.mean().item<double>()}, {"median", median},
                                                   {"p95", p95}, {"max", err.max().item<double>()}}},
                            {"joint_change_deg", joints},
                            {"clips", clips}};
  write_file_atomic(staged.path("refit_summary.json"), summary.dump(1));
  staged.commit();
  const auto summary_path = (fs::path(a.out) / "refit_summary.json").string();
  log_info(fmt::format("refit: {} clips, {} frames -> {}; keypoints kept to {:.2f} mm (median), {:.2f} mm (p95); "
                       "mean rotation change per body joint (deg):\n{}summary: {}",
                       files.size(), frames, a.out, median, p95, table, summary_path));
  return 0;
}

// Converts a weights file of format 1 (a LibTorch archive) into format 2 (npz): ik/weights.h.
int run_upgrade_weights(const DataArgs& a) {
  SF_THROW_IF(a.inputs.size() != 1, "upgrade-weights: give one weights file, got {}", a.inputs.size());
  const std::string& in = a.inputs[0];
  SF_THROW_IF(!path_exists(in), "upgrade-weights: weights file '{}' does not exist", in);
  SF_THROW_IF(!is_libtorch_archive(in), "upgrade-weights: {} is not a LibTorch archive (format 1); a format-2 file "
              "needs no conversion", in);
  LoadedWeights w = load_legacy_skelformer_weights(in);
  save_skelformer_weights(a.out, w.model, w.meta);
  (void)load_skelformer_weights(a.out);  // the file reads back
  log_info(fmt::format("upgrade-weights: {} ({} parameters, layout {}) -> {}", in, w.model->num_parameters(),
                       w.meta.layout, a.out));
  return 0;
}

int run_data(const std::vector<std::string>& args) {
  CLI::App app{"Motion data tools"};
  app.require_subcommand(1);
  DataArgs a;
  auto* b2a = app.add_subcommand("bvh2amass", "retarget BVH clips onto the body and write AMASS npz");
  b2a->add_option("inputs", a.inputs, "BVH files or folders")->required();
  b2a->add_option("--out", a.out, "output .npz (one input file) or folder (written only when every clip converts)")
      ->required();
  b2a->add_option("--body", a.body_name, "body model: 'default' or an SMPL+H-layout npz")->capture_default_str();
  b2a->add_option("--scale", a.scale, "file units -> metres (0 = CMU units)")->capture_default_str();
  b2a->add_option("--fps", a.fps, "subsample to about this rate (0 = keep every frame)")->capture_default_str();
  b2a->add_flag("--keep-first", a.keep_first, "keep frame 0 (CMU conversions add a T-pose there, dropped by default)");
  auto* refit = app.add_subcommand(
      "refit", "re-express motion clips in the pose convention of IK weights trained on SMPL fits (AMASS npz out)");
  refit->add_option("inputs", a.inputs, "motion files (.bvh, AMASS .npz) or folders (recursive)")
      ->required();
  refit->add_option("--out", a.out, "output folder: <clip>.npz per clip and refit_summary.json (written only when every clip refits)")->required();
  refit->add_option("--weights", a.weights, "IK weights whose convention the clips take (default: the shipped ones)");
  refit->add_option("--body", a.body_name, "body model: 'default' or an SMPL+H-layout npz")->capture_default_str();
  refit->add_option("--fps", a.fps, "subsample to about this rate (0 = keep every frame)")->capture_default_str();
  refit->add_option("--pose-iterations", a.pose_iterations, "pose refinement steps (solve's default: 2)")
      ->capture_default_str();
  auto* prior = app.add_subcommand("pose-prior",
                                    "fit the optimisation solvers' Gaussian-mixture pose prior on training poses");
  prior->add_option("inputs", a.inputs, "motion files or folders, one source each (as train --data)")->required();
  prior->add_option("--out", a.out, "output prior file (.npz)")->required();
  prior->add_option("--body", a.body_name, "body model: 'default' or an SMPL+H-layout npz")->capture_default_str();
  prior->add_option("--data-weights", a.data_weights, "sampling weight of each input, in order (as train)")
      ->delimiter(',');
  prior->add_option("--validation-clips", a.validation_clips,
                    "clip names or patterns held out (default: train's held-out CMU clips and AIST++ dancers)")
      ->delimiter(',');
  prior->add_option("--components", a.gmm.components, "mixture components")->capture_default_str();
  prior->add_option("--iterations", a.gmm.iterations, "EM iterations at most")->capture_default_str();
  prior->add_option("--samples", a.samples, "training poses drawn (by source weight)")->capture_default_str();
  prior->add_option("--seed", a.gmm.seed, "random seed")->capture_default_str();
  auto* upgrade = app.add_subcommand(
      "upgrade-weights", "convert IK weights of format 1 (a LibTorch archive, before 2026-12-18) into an npz "
                         "(format 2); LibTorch's reader trusts the file: convert only files you made");
  upgrade->add_option("inputs", a.inputs, "the format-1 weights file")->required()->expected(1);
  upgrade->add_option("--out", a.out, "output weights file (.npz)")->required();
  if (int rc = parse_args(app, args); rc >= 0) return rc;
  if (upgrade->parsed()) return run_upgrade_weights(a);
  if (prior->parsed()) return run_pose_prior(a);
  if (b2a->parsed()) return run_bvh2amass(a);
  return run_refit(a);
}

}  // namespace
SF_REGISTER_COMMAND("data", "motion data tools (bvh2amass: retarget BVH onto the SMPL+H body; refit: one pose "
                    "convention; pose-prior: the optimisation solvers' learned prior; upgrade-weights: old IK weights to npz)",
                    run_data);
}  // namespace skelformer::cli
