// The options of `skelformer solve`, shared by the CLI's solve command and the LibTorch-free launcher
// (apps/launcher), so both parse the same flags with the same help, defaults and checks; and the choice between
// the LibTorch-free path (sf_runtime) and the LibTorch one.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "fit_flags.h"
#include "skelformer/runtime/solver.h"

namespace skelformer::cli {

struct SolveFlags {
  std::string in, out, weights, body = "default", format = "auto", device = "cpu";
  std::string solver = "transformer", prior;
  std::string backend = "auto";  // auto | eigen | libtorch
  // The optimisation solvers' settings, with fit/optim_fit.h's OptimFitOptions defaults (the CLI's solve checks
  // that they agree: that header needs LibTorch, this one must not).
  int optim_iterations = 100;
  int64_t optim_batch = 64;
  double optim_sigma = 0.02;
  bool no_mirror = false, vertices = false;
  int64_t batch = SolveSettings{}.batch;
  double min_confidence = SolveSettings{}.min_confidence;
  FitFlags fit;

  /// The command's description, shown by --help.
  static const char* description();
  /// Adds every option of `solve` to `app`.
  void add_to(CLI::App* app);
  /// The checks that need no file: --format, --device, --solver, --backend values. Throws Error.
  void check() const;
  /// "npz" or "json" (from --format, or --out's extension with --format auto).
  std::string output_format() const;
  /// The settings of the network-and-fits path from the flags.
  SolveSettings settings() const;
  /// Whether the LibTorch-free path can run this request; when not, `why` says what needs LibTorch (another
  /// solver, CUDA, --vertices, a body file, no default body file yet, --backend libtorch).
  bool runtime_can_solve(std::string* why) const;
};

/// The default body's file for the LibTorch-free path: the user's cache (default_body_cache_path()), else the
/// copy the build wrote (build/default_body/), else "".
std::string default_body_file();

/// `solve` on the LibTorch-free path (sf_runtime): reads the keypoints, the weights and the cached default body,
/// solves, logs the stages and the keypoint error as the LibTorch path does, writes --out. Returns the exit code;
/// throws Error on bad input.
int run_solve_without_libtorch(const SolveFlags& flags);

}  // namespace skelformer::cli
