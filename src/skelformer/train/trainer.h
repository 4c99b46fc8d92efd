// Training the skeletal transformer (paper Sec. 3.5, 4.3; `skelformer train`).
//
// Per iteration: a batch (training_batch.h), the network, FK of the prediction through BodySubset, and
//   L = w_local  * mean geodesic(Theta_hat, Theta)            local rotations (Eq. 3)
//     + w_global * mean geodesic(G_hat, G)                    global rotations after FK
//     + w_kp     * smooth-L1(K_hat, K)                        keypoints, in centimetres (beta = 1 cm)
//     + w_vert   * smooth-L1(V_hat, V)                        loss vertices, in centimetres
//     + w_betas  * mean (beta_hat - beta)^2                   shape
// AdamW; lr warm-up from lr * warmup_factor over `warmup` iterations, then cosine decay to lr_min.
// Validation on held-out clips every `validate_every` iterations under the paper's protocol (20 % occlusion,
// sigma = 20 mm), with the mirror test; the best model (lowest validation MPVPE) is kept as best.npz.
// Checkpoints (last.npz + last.optim.pt + state.json in out_dir, replaced as one unit: train/checkpoint_files.h)
// every `checkpoint_every` iterations and at the end; --resume continues from them; init_weights starts a new run (new optimiser, new lr schedule) from trained
// weights, e.g. to fine-tune on other data or augmentation. Each iteration seeds the generator with seed + iteration, so a resumed run draws
// the same batches as an uninterrupted one.
#pragma once

#include <cstdint>
#include <string>

#include "skelformer/body/body_model.h"
#include "skelformer/runtime/skelformer_options.h"
#include "skelformer/train/pose_data.h"
#include "skelformer/train/training_batch.h"

namespace skelformer {

struct LossWeights {
  double local_rotation = 1.0, global_rotation = 1.0, keypoints = 0.1, vertices = 0.1, betas = 0.1;
};

struct TrainOptions {
  std::string layout = "wholebody65";
  int64_t iterations = 50000;
  int64_t batch = 1024;
  double lr = 1e-3;
  double warmup_factor = 1e-4;
  int64_t warmup = 2000;
  double lr_min = 1e-7;
  double weight_decay = 1e-2;
  int64_t loss_vertices = 1024;     // vertex subset for the vertex loss (0 = all)
  LossWeights loss;
  AugmentOptions augment;
  int64_t validate_every = 500;
  int64_t checkpoint_every = 500;
  int64_t validation_frames = 2000; // held-out frames used by the periodic validation
  std::string out_dir;              // checkpoints (required)
  bool resume = false;
  std::string init_weights;         // start from these weights (fresh optimiser and schedule); not with resume
  uint64_t seed = 0;
  std::string device = "auto";      // "auto" (CUDA when available), "cpu", "cuda"
  double time_limit_s = 0;          // > 0: stop (with a checkpoint) after this much wall time
  std::string info;                 // stored in the weight files
  void validate() const;
};

/// lr at `iteration` (0-based) for the schedule above.
double learning_rate(const TrainOptions& o, int64_t iteration);

struct ValidationMetrics {
  double mpjpe_mm = 0, mpvpe_mm = 0, rotation_error_deg = 0, body_rotation_error_deg = 0;
  int64_t frames = 0;
};

struct TrainSummary {
  int64_t iterations = 0;           // completed iterations
  double first_loss = 0, last_loss = 0;  // mean loss of the first / last 10 % of this run's iterations
  ValidationMetrics best;           // best validation (empty when no held-out data)
  int64_t best_iteration = -1;
  double samples_per_second = 0;
  double wall_seconds = 0;
};

/// Trains (or resumes) and writes out_dir/{last.npz, last.optim.pt, state.json, best.npz}.
TrainSummary train_skelformer(const SkelFormerOptions& model_options, const TrainOptions& options,
                              const BodyModel& body, const PoseData& data);

}  // namespace skelformer
