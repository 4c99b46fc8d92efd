// The flags of the fits after the network (root, shape, pose refinement; docs/ik.md), shared by `solve`,
// `capture` and `bench studio` so the three take the same names with the same defaults as SolveOptions.
#pragma once

#include <CLI/CLI.hpp>

#include "skelformer/runtime/solver.h"

namespace skelformer::cli {

struct FitFlags {
  bool no_root_fit = false, no_shape_fit = false, refine_hands = false;
  double shape_prior = SolveSettings{}.shape_prior, pose_prior = SolveSettings{}.pose_prior;
  int pose_iterations = SolveSettings{}.pose_iterations;

  /// Adds --no-root-fit, --no-shape-fit, --shape-prior, --pose-iterations, --pose-prior, --refine-hands.
  void add_to(CLI::App* app);
  /// Writes the parsed values into `so` (refine_root, fit_shape, shape_prior, pose_iterations, pose_prior,
  /// refine_hands).
  void apply(SolveSettings& so) const;
};

}  // namespace skelformer::cli
