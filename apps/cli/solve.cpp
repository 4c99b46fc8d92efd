// skelformer solve: 3D keypoints npz -> SMPL+H poses / betas / translation (IK results npz or JSON).
#include <torch/torch.h>

#include <algorithm>
#include <chrono>

#include <nlohmann/json.hpp>

#include "command.h"
#include "fit_flags.h"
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
  CLI::App app{"Solve SMPL+H pose and shape from 3D keypoints with the skeletal transformer"};
  std::string in, out, weights, body_name = "default", format = "auto", device = "cpu";
  std::string solver_name = "transformer", prior_path;
  SolveOptions defaults;
  int optim_iterations = defaults.optim.iterations;
  int64_t optim_batch = defaults.optim.batch;
  double optim_sigma = defaults.optim.sigma_m;
  bool no_mirror = false, vertices = false;
  FitFlags fit;
  int64_t batch = 1024;
  double min_conf = 0.0;
  app.add_option("--keypoints", in, "3D keypoints npz (keypoints [F,K,3], confidence [F,K], layout, fps)")->required();
  app.add_option("--out", out, "output: IK results npz (AMASS-compatible), or .json")->required();
  app.add_option("--weights", weights, "weights file (default: $SKELFORMER_WEIGHTS, else the shipped weights)");
  app.add_option("--body", body_name, "body model: 'default' or an SMPL+H-layout npz")->capture_default_str();
  app.add_flag("--no-mirror", no_mirror, "turn the mirror test off (about twice as fast, less accurate)");
  fit.add_to(&app);
  app.add_option("--solver", solver_name, "transformer | optim (SMPLify-style fit from the mean pose) | optim-temporal "
                 "(with a smoothness term) | transformer+refine (the transformer, then the temporal fit from its answer)")
      ->capture_default_str();
  app.add_option("--prior", prior_path, "the optimisation solvers' pose prior (default: $SKELFORMER_POSE_PRIOR, else "
                 "the shipped weights/pose_prior_gmm.npz)");
  app.add_option("--optim-iterations", optim_iterations, "L-BFGS iterations per stage and batch of the optimisation solvers")
      ->capture_default_str();
  app.add_option("--optim-batch", optim_batch, "frames per L-BFGS problem (optim-temporal: per chunk)")
      ->capture_default_str();
  app.add_option("--optim-sigma", optim_sigma, "keypoint noise (m per axis) assumed by optim / optim-temporal")
      ->capture_default_str();
  app.add_flag("--vertices", vertices, "also write the posed vertices [F,V,3]");
  app.add_option("--batch", batch, "frames per network call")->capture_default_str();
  app.add_option("--min-confidence", min_conf, "keypoints with confidence <= this are missing")->capture_default_str();
  app.add_option("--format", format, "npz | json | auto (from the --out extension)")->capture_default_str();
  app.add_option("--device", device, "cpu | cuda")->capture_default_str();
  if (int rc = parse_args(app, args); rc >= 0) return rc;
  SF_THROW_IF(format != "auto" && format != "npz" && format != "json", "--format must be npz, json or auto");
  if (format == "auto") format = out.size() > 5 && out.substr(out.size() - 5) == ".json" ? "json" : "npz";
  SF_THROW_IF(device != "cpu" && device != "cuda", "--device must be cpu or cuda");
  SF_THROW_IF(device == "cuda" && !torch::cuda::is_available(), "--device cuda: this LibTorch has no CUDA device");

  const auto& names = SolveOptions::solvers();  // the solver and its prior are checked before any reading
  SF_THROW_IF(std::find(names.begin(), names.end(), solver_name) == names.end(),
              "--solver: unknown solver '{}' (expected transformer, optim, optim-temporal or transformer+refine)",
              solver_name);
  PoseGmm prior;
  if (solver_name != "transformer") prior = read_pose_gmm(resolve_pose_prior_path(prior_path, SKELFORMER_SOURCE_DIR));

  const auto t_start = std::chrono::steady_clock::now();
  auto k = read_keypoints3d_npz(in);
  // The library answers frames without a visible keypoint with the mean pose; a file where every frame is like that
  // has nothing to solve, so it is refused here rather than written as a result of mean poses.
  SF_THROW_IF(std::none_of(k.confidence.begin(), k.confidence.end(), [&](float c) { return c > min_conf; }),
              "{}: 'confidence': no visible keypoint in any frame (every confidence is <= --min-confidence {})", in,
              min_conf);
  const std::string wpath = resolve_weights_path(weights, SKELFORMER_SOURCE_DIR);
  auto body = load_body_model(body_name);
  IkSolver solver(load_skelformer_weights(wpath), body, wpath, device == "cuda" ? at::kCUDA : at::kCPU);
  auto kp = torch::from_blob(k.keypoints.data(), {k.frames, k.num_keypoints, 3}, torch::kFloat).clone();  // [F, K, 3]
  auto conf = torch::from_blob(k.confidence.data(), {k.frames, k.num_keypoints}, torch::kFloat).clone();   // [F, K]
  // The file's arrays are no longer needed once they are tensors: a long capture would otherwise hold them twice
  // for the whole solve (docs/memory.md).
  release_arrays(k);
  SolveOptions so;
  so.solver = solver_name;
  so.optim.iterations = optim_iterations;
  so.optim.batch = optim_batch;
  so.optim.sigma_m = optim_sigma;
  so.fps = k.fps > 0 ? k.fps : 30.0;
  if (solver_name != "transformer") so.pose_prior_gmm = &prior;
  so.mirror_test = !no_mirror;
  so.vertices = vertices;
  so.batch = batch;
  so.min_confidence = min_conf;
  fit.apply(so);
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
