// SolveFlags (solve_flags.h) and the LibTorch-free solve.
#include "solve_flags.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/log.h"
#include "skelformer/io/keypoints3d_io.h"
#include "skelformer/runtime/results_file.h"

namespace skelformer::cli {

const char* SolveFlags::description() {
  return "Solve SMPL+H pose and shape from 3D keypoints with the skeletal transformer";
}

void SolveFlags::add_to(CLI::App* app) {
  app->add_option("--keypoints", in, "3D keypoints npz (keypoints [F,K,3], confidence [F,K], layout, fps)")->required();
  app->add_option("--out", out, "output: IK results npz (AMASS-compatible), or .json")->required();
  app->add_option("--weights", weights, "weights file (default: $SKELFORMER_WEIGHTS, else the shipped weights)");
  app->add_option("--body", body, "body model: 'default' or an SMPL+H-layout npz")->capture_default_str();
  app->add_flag("--no-mirror", no_mirror, "turn the mirror test off (about twice as fast, less accurate)");
  fit.add_to(app);
  app->add_option("--solver", solver, "transformer | optim (SMPLify-style fit from the mean pose) | optim-temporal "
                  "(with a smoothness term) | transformer+refine (the transformer, then the temporal fit from its answer)")
      ->capture_default_str();
  app->add_option("--prior", prior, "the optimisation solvers' pose prior (default: $SKELFORMER_POSE_PRIOR, else "
                  "the shipped weights/pose_prior_gmm.npz)");
  app->add_option("--optim-iterations", optim_iterations, "L-BFGS iterations per stage and batch of the optimisation "
                  "solvers")->capture_default_str();
  app->add_option("--optim-batch", optim_batch, "frames per L-BFGS problem (optim-temporal: per chunk)")
      ->capture_default_str();
  app->add_option("--optim-sigma", optim_sigma, "keypoint noise (m per axis) assumed by optim / optim-temporal")
      ->capture_default_str();
  app->add_flag("--vertices", vertices, "also write the posed vertices [F,V,3]");
  app->add_option("--batch", batch, "frames per network call")->capture_default_str();
  app->add_option("--min-confidence", min_confidence, "keypoints with confidence <= this are missing")
      ->capture_default_str();
  app->add_option("--format", format, "npz | json | auto (from the --out extension)")->capture_default_str();
  app->add_option("--device", device, "cpu | cuda")->capture_default_str();
  app->add_option("--backend", backend, "auto (without LibTorch where the request allows: the transformer solver on "
                  "the CPU with the default body and no --vertices) | eigen (that path, else an error) | libtorch")
      ->capture_default_str();
}

void SolveFlags::check() const {
  SF_THROW_IF(format != "auto" && format != "npz" && format != "json", "--format must be npz, json or auto");
  SF_THROW_IF(device != "cpu" && device != "cuda", "--device must be cpu or cuda");
  SF_THROW_IF(backend != "auto" && backend != "eigen" && backend != "libtorch",
              "--backend must be auto, eigen or libtorch, got '{}'", backend);
  static const char* const solvers[] = {"transformer", "optim", "optim-temporal", "transformer+refine"};
  SF_THROW_IF(std::find(std::begin(solvers), std::end(solvers), solver) == std::end(solvers),
              "--solver: unknown solver '{}' (expected transformer, optim, optim-temporal or transformer+refine)",
              solver);
}

std::string SolveFlags::output_format() const {
  if (format != "auto") return format;
  return out.size() > 5 && out.substr(out.size() - 5) == ".json" ? "json" : "npz";
}

SolveSettings SolveFlags::settings() const {
  SolveSettings s;
  s.mirror_test = !no_mirror;
  s.vertices = vertices;
  s.batch = batch;
  s.min_confidence = min_confidence;
  fit.apply(s);
  return s;
}

bool SolveFlags::runtime_can_solve(std::string* why) const {
  auto no = [&](std::string reason) {
    if (why) *why = std::move(reason);
    return false;
  };
  if (backend == "libtorch") return no("--backend libtorch");
  if (solver != "transformer") return no("--solver " + solver);
  if (device != "cpu") return no("--device " + device);
  if (vertices) return no("--vertices");
  if (body != "default") return no("--body " + body);
  if (default_body_file().empty())
    return no("the default body is not cached yet (" + default_body_cache_path() + ") and the build has no copy");
  return true;
}

std::string default_body_file() {
  const std::string cache = default_body_cache_path();
  if (!cache.empty() && path_exists(cache)) return cache;
#ifdef SKELFORMER_BUILT_BODY_DIR
  const std::string built = std::string(SKELFORMER_BUILT_BODY_DIR) + "/" + default_body_cache_file_name();
  if (path_exists(built)) return built;
#endif
  return "";
}

int run_solve_without_libtorch(const SolveFlags& flags) {
  const auto t_start = std::chrono::steady_clock::now();
  const SolveSettings settings = flags.settings();
  settings.validate();
  Keypoints3D k = read_keypoints3d_npz(flags.in);
  // Frames without a visible keypoint get the mean pose; a file where every frame is like that has nothing to
  // solve, so it is refused rather than written as a result of mean poses.
  SF_THROW_IF(std::none_of(k.confidence.begin(), k.confidence.end(), [&](float c) { return c > flags.min_confidence; }),
              "{}: 'confidence': no visible keypoint in any frame (every confidence is <= --min-confidence {})",
              flags.in, flags.min_confidence);
  const std::string wpath = resolve_weights_path(flags.weights, SKELFORMER_SOURCE_DIR);
  const WeightsFile weights = read_weights_file(wpath);
  const BodyArrays body = read_default_body_cache_arrays(default_body_file());
  const runtime::Solver solver(weights, body, wpath);
  log_info(fmt::format("solve: {} frames of '{}' with {}, solver transformer (mirror test {}; without LibTorch)",
                       k.frames, k.layout, wpath, settings.mirror_test ? "on" : "off"));
  const double load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  // The triangulation diagnostics are not needed, and the keypoints are freed once the solver has its copies
  // (docs/memory.md).
  std::vector<float>().swap(k.reprojection_error);
  std::vector<int32_t>().swap(k.views_used);
  auto r = solver.solve(std::move(k.keypoints), std::move(k.confidence), k.num_keypoints, k.layout, settings);
  {
    std::string t = fmt::format("loading {:.2f} s", load_s);
    double solve_s = 0;
    for (const auto& [stage, sec] : r.stage_seconds) t += fmt::format(", {} {:.2f} s", stage, sec), solve_s += sec;
    log_info(fmt::format("solve: {} ({:.0f} frames/s after loading)", t, k.frames / std::max(1e-9, solve_s)));
  }
  {
    std::vector<float> err;
    for (float e : r.keypoint_error)
      if (std::isfinite(e)) err.push_back(e);
    if (!err.empty()) {
      std::vector<float> sorted = err;
      std::sort(sorted.begin(), sorted.end());
      // Linear interpolation between order statistics, as torch.quantile.
      auto at = [&](double q) {
        const double pos = q * (sorted.size() - 1);
        const size_t lo = static_cast<size_t>(std::floor(pos)), hi = std::min(lo + 1, sorted.size() - 1);
        return 1000 * (sorted[lo] + (pos - lo) * (sorted[hi] - sorted[lo]));
      };
      int64_t worst = 0;
      for (int64_t f = 0; f < r.frames; ++f)
        if (std::isfinite(r.keypoint_error[f]) &&
            !(std::isfinite(r.keypoint_error[worst]) && r.keypoint_error[worst] >= r.keypoint_error[f]))
          worst = f;
      log_info(fmt::format("solve: keypoints of the answer vs the input, mean per frame: median {:.1f} mm, p95 {:.1f} mm, "
                           "worst {:.1f} mm (frame {}){}", at(0.5), at(0.95), at(1.0), worst,
                           r.noise_m >= 0 ? fmt::format("; estimated keypoint noise {:.1f} mm per axis", 1000 * r.noise_m)
                                          : std::string()));
    }
  }
  const auto t_write = std::chrono::steady_clock::now();
  if (flags.output_format() == "json") {
    runtime::write_results_json(flags.out, r, k.fps);
  } else {
    runtime::write_results_npz(flags.out, r, k.fps);
  }
  log_info(fmt::format("solve: wrote {} in {:.2f} s", flags.out,
                       std::chrono::duration<double>(std::chrono::steady_clock::now() - t_write).count()));
  return 0;
}

}  // namespace skelformer::cli
