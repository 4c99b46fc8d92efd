// Throughput of the skeletal transformer (for `skelformer bench ik` and benchmarks/ik_bench.cpp).
#pragma once

#include <cstdint>
#include <string>

#include "skelformer/body/body_model.h"
#include "skelformer/runtime/skelformer_options.h"
#include "skelformer/ik/solver.h"

namespace skelformer {

struct IkThroughput {
  int64_t parameters = 0;
  int64_t macs_per_frame = 0;
  double frames_per_second = 0;  // network forward (eval mode, no grad), incl. SVD orthogonalisation
  double ms_per_call = 0;
};

/// Times `repeats` forward calls of a randomly initialised model on random keypoints [batch, K, 3] (20 %
/// occluded), after one warm-up call; mirror_test doubles the work as in `solve`. A non-empty `profile_path`
/// records the timed calls with LibTorch's profiler and writes a Chrome trace there.
IkThroughput measure_inference(const SkelFormerOptions& options, int64_t batch, int repeats, bool mirror_test,
                               const std::string& profile_path = "");

/// Training samples per second (batch construction with FK + augmentation, forward, losses, backward, AdamW
/// step) over `iterations` iterations after one warm-up iteration, on `body` with `layout`.
double measure_training(const SkelFormerOptions& options, const BodyModel& body, const std::string& layout,
                        int64_t batch, int iterations);

struct SolverThroughput {
  double frames_per_second = 0;  // end to end: solver.solve() on `frames` frames
  double ms_per_call = 0;
  int calls = 0;
};

/// End-to-end throughput of one solver (`options.solver`): solve() on `frames` frames of the body's keypoints
/// (random poses within the joint limits, random root turns, 20 % occluded, 10 mm noise), timed over `calls`
/// calls after one warm-up call (calls <= 0: as many as fit in about 2 s, at least 1).
SolverThroughput measure_solver(const IkSolver& solver, const SolveOptions& options, int64_t frames, int calls);

}  // namespace skelformer
