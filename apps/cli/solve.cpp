// skelformer solve: 3D keypoints npz -> SMPL+H poses / betas / translation (IK results npz or JSON).
#include <torch/torch.h>

#include <algorithm>
#include <chrono>

#include <nlohmann/json.hpp>

#include "command.h"
#include "solve_flags.h"
#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/log.h"
#include "skelformer/ik/solver.h"
#include "skelformer/ik/weights.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/io/keypoints3d_io.h"
#include "skelformer/io/motion_io.h"

namespace skelformer::cli {
namespace {

// Frees a Keypoints3D's per-frame arrays (clear() alone keeps their capacity).
void release_arrays(Keypoints3D& k) {
  std::vector<float>().swap(k.keypoints);
  std::vector<float>().swap(k.confidence);
  std::vector<float>().swap(k.reprojection_error);
  std::vector<int32_t>().swap(k.views_used);
}

std::string results_json(const SolveResult& r, double fps, bool with_vertices) {
  auto rows = [](const at::Tensor& t) {
    auto c = t.to(torch::kDouble).contiguous();
    nlohmann::json j = nlohmann::json::array();
    const int64_t F = c.size(0), W = c.numel() / std::max<int64_t>(1, F);
    auto p = c.data_ptr<double>();
    for (int64_t f = 0; f < F; ++f) j.push_back(std::vector<double>(p + f * W, p + (f + 1) * W));
    return j;
  };
  nlohmann::json j;
  j["mocap_framerate"] = fps;
  j["gender"] = "neutral";
  j["frames"] = r.poses.size(0);
  j["poses"] = rows(r.poses);
  auto b = r.betas.to(torch::kDouble).contiguous();
  j["betas"] = std::vector<double>(b.data_ptr<double>(), b.data_ptr<double>() + b.numel());
  j["betas_per_frame"] = rows(r.betas_per_frame);
  j["trans"] = rows(r.trans);
  j["joints"] = rows(r.joints.reshape({r.joints.size(0), -1}));
  auto e = r.keypoint_error.to(torch::kDouble).contiguous();  // NaN (no visible keypoint) is written as null
  j["keypoint_error"] = std::vector<double>(e.data_ptr<double>(), e.data_ptr<double>() + e.numel());
  if (with_vertices) j["vertices"] = rows(r.vertices.reshape({r.vertices.size(0), -1}));
  return j.dump() + "\n";
}

int run_solve(const std::vector<std::string>& args) {
  CLI::App app{SolveFlags::description()};
  SolveFlags flags;
  const OptimFitOptions defaults;
  SF_CHECK(flags.optim_iterations == defaults.iterations && flags.optim_batch == defaults.batch &&
           flags.optim_sigma == defaults.sigma_m);  // solve_flags.h repeats these defaults
  flags.add_to(&app);
  if (int rc = parse_args(app, args); rc >= 0) return rc;
  flags.check();
  std::string why;
  if (flags.runtime_can_solve(&why)) return run_solve_without_libtorch(flags);
  SF_THROW_IF(flags.backend == "eigen", "--backend eigen: this request needs LibTorch ({})", why);
  const std::string format = flags.output_format(), &in = flags.in, &out = flags.out, &solver_name = flags.solver;
  const bool vertices = flags.vertices;
  const double min_conf = flags.min_confidence;
  SF_THROW_IF(flags.device == "cuda" && !torch::cuda::is_available(), "--device cuda: this LibTorch has no CUDA device");
  PoseGmm prior;
  if (solver_name != "transformer") prior = read_pose_gmm(resolve_pose_prior_path(flags.prior, SKELFORMER_SOURCE_DIR));

  const auto t_start = std::chrono::steady_clock::now();
  auto k = read_keypoints3d_npz(in);
  // The library answers frames without a visible keypoint with the mean pose; a file where every frame is like that
  // has nothing to solve, so it is refused here rather than written as a result of mean poses.
  SF_THROW_IF(std::none_of(k.confidence.begin(), k.confidence.end(), [&](float c) { return c > min_conf; }),
              "{}: 'confidence': no visible keypoint in any frame (every confidence is <= --min-confidence {})", in,
              min_conf);
  const std::string wpath = resolve_weights_path(flags.weights, SKELFORMER_SOURCE_DIR);
  auto body = load_body_model(flags.body);
  IkSolver solver(load_skelformer_weights(wpath), body, wpath, flags.device == "cuda" ? at::kCUDA : at::kCPU);
  auto kp = torch::from_blob(k.keypoints.data(), {k.frames, k.num_keypoints, 3}, torch::kFloat).clone();  // [F, K, 3]
  auto conf = torch::from_blob(k.confidence.data(), {k.frames, k.num_keypoints}, torch::kFloat).clone();   // [F, K]
  // The file's arrays are no longer needed once they are tensors: a long capture would otherwise hold them twice
  // for the whole solve (docs/memory.md).
  release_arrays(k);
  SolveOptions so;
  static_cast<SolveSettings&>(so) = flags.settings();
  so.solver = solver_name;
  so.optim.iterations = flags.optim_iterations;
  so.optim.batch = flags.optim_batch;
  so.optim.sigma_m = flags.optim_sigma;
  so.fps = k.fps > 0 ? k.fps : 30.0;
  if (solver_name != "transformer") so.pose_prior_gmm = &prior;
  log_info(fmt::format("solve: {} frames of '{}' with {}, solver {} (mirror test {})", k.frames, k.layout, wpath,
                       so.solver, so.mirror_test ? "on" : "off"));
  const double load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  auto r = solver.solve(kp, conf, k.layout, so);
  // Only what is written stays for the writing, which copies every array again (docs/memory.md).
  kp = conf = at::Tensor();
  r.rotations = r.visible_count = at::Tensor();
  {
    std::string t = fmt::format("loading {:.2f} s", load_s);
    double solve_s = 0;
    for (const auto& [stage, sec] : r.stage_seconds) t += fmt::format(", {} {:.2f} s", stage, sec), solve_s += sec;
    log_info(fmt::format("solve: {} ({:.0f} frames/s after loading)", t, k.frames / std::max(1e-9, solve_s)));
  }
  {
    auto err = r.keypoint_error.masked_select(torch::isfinite(r.keypoint_error));
    if (err.numel() > 0) {
      auto at = [&](double q) { return 1000 * err.quantile(q).item<double>(); };
      const int64_t worst = torch::nan_to_num(r.keypoint_error, -1.0).argmax().item<int64_t>();
      log_info(fmt::format("solve: keypoints of the answer vs the input, mean per frame: median {:.1f} mm, p95 {:.1f} mm, "
                           "worst {:.1f} mm (frame {}){}", at(0.5), at(0.95), at(1.0), worst,
                           r.noise_m >= 0 ? fmt::format("; estimated keypoint noise {:.1f} mm per axis", 1000 * r.noise_m)
                                          : std::string()));
    }
  }
  const auto t_write = std::chrono::steady_clock::now();
  if (format == "json") {
    write_file_atomic(out, results_json(r, k.fps, vertices));
  } else {
    MotionSequence m;
    m.poses = r.poses;
    m.trans = r.trans;
    m.betas = r.betas;
    m.betas_per_frame = r.betas_per_frame;
    m.joints = r.joints;
    m.keypoint_error = r.keypoint_error;
    if (vertices) m.vertices = r.vertices;
    m.fps = k.fps;
    m.gender = "neutral";
    write_amass_npz(out, m);
  }
  log_info(fmt::format("solve: wrote {} in {:.2f} s", out,
                       std::chrono::duration<double>(std::chrono::steady_clock::now() - t_write).count()));
  return 0;
}

}  // namespace
SF_REGISTER_COMMAND("solve", "3D keypoints -> SMPL+H pose, shape and translation (skeletal transformer)", run_solve);
}  // namespace skelformer::cli
