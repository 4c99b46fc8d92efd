// Inference with a trained SkelFormer (`skelformer solve`): 3D keypoints -> SMPL+H poses, betas, translation.
//
//   1. The input layout is mapped onto the weights' layout by keypoint name; keypoints it lacks are missing.
//      A keypoint is visible when its confidence > min_confidence and it is finite.
//   2. The network runs in batches; with the mirror test (paper Sec. 4.3, on by default) it also runs on the
//      mirrored input (x -> -x, left/right keypoints swapped), mirrors that answer back and averages the two:
//      rotations by SO(3) projection of their sum (the chordal mean), betas arithmetically.
//   3. Betas: the mean of the per-frame betas (weighted by visible keypoints), then (fit_shape) the sequence's
//      least-squares shape with a prior around that mean (fit_sequence_betas, sequence_fit.h).
//   4. Root: per frame, the rotation about the root joint (refine_root) and the translation that move the posed
//      keypoints onto the input, weighted by confidence, with `trans_iterations` reweightings that down-weight
//      keypoints farther than 5 cm from the fit (outliers) (fit_root, sequence_fit.h).
//   5. Pose: a few Levenberg-Marquardt steps on the body joints' local rotations and the translation that move the posed
//      keypoints onto the input, with a prior that holds each rotation near the network's answer where the
//      keypoints do not decide it (refine_pose, pose_refine.h).
//   6. Joints (and vertices on request) come from the body's forward() with poses, aggregated betas and trans.
//
// Other solvers (SolveOptions::solver; optim_fit.h): "optim" replaces steps 2-5 by the SMPLify-style fit from the
// network's mean pose (root and translation from step 4's fit), "optim-temporal" adds its smoothness term, and
// "transformer+refine" runs the whole path above, then the temporal fit from its answer, anchored to it, with
// the keypoint noise that step 5 estimated; frames that the fit moves away from the keypoints keep step 5's answer.
#pragma once

#include <ATen/Tensor.h>

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "skelformer/body/body_model.h"
#include "skelformer/fit/body_subset.h"
#include "skelformer/fit/optim_fit.h"
#include "skelformer/fit/pose_gmm.h"
#include "skelformer/ik/weights.h"
#include "skelformer/runtime/solver.h"  // SolveSettings

namespace skelformer {

/// The settings of every solver: the network-and-fits ones (runtime/solver.h's SolveSettings, which the
/// LibTorch-free path takes too) and what only this path has.
struct SolveOptions : SolveSettings {
  at::Tensor finger_rotations;  // optional [F, J - 22, 3, 3] local: known finger rotations (joints 22..), used
                                // instead of the network's before the fits (e.g. a clip's own fingers)
  std::string solver = "transformer";  // transformer | optim | optim-temporal | transformer+refine (solvers())
  const PoseGmm* pose_prior_gmm = nullptr;  // the learned prior, needed by every solver but "transformer"
  OptimFitOptions optim;        // the optimisation fit's settings (`temporal` and the anchor follow `solver`)
  double refine_anchor_rad = 0.1;  // transformer+refine: the anchor's sigma (optim_fit.h)
  double refine_max_error_gain = 1.5;  // transformer+refine: a frame whose mean keypoint distance grows beyond
                                       // this factor (+ 5 mm) keeps the transformer's answer
  double fps = 30.0;            // frame rate (the temporal term)
  void validate() const;
  /// The solver names, in the order of the benchmark tables.
  static const std::vector<std::string>& solvers();
};

struct SolveResult {
  at::Tensor rotations;        // [F, J, 3, 3] local rotations
  at::Tensor poses;            // [F, 3J] axis-angle (AMASS layout)
  at::Tensor betas_per_frame;  // [F, S]
  at::Tensor betas;            // [S] aggregated
  at::Tensor trans;            // [F, 3] metres
  at::Tensor joints;           // [F, J, 3] metres, world frame
  at::Tensor vertices;         // [F, V, 3] when requested
  at::Tensor visible_count;    // [F] int64 visible keypoints per frame
  double noise_m = -1;         // keypoint noise estimated by the pose refinement (per-axis sigma, m); -1 if none
  at::Tensor keypoint_error;   // [F] mean distance (m) of the answer's keypoints from the visible input ones (NaN: none)
  // Wall seconds per stage, in order: "network", "root fit" (both of its runs), "shape fit" (with fit_shape),
  // "pose refinement", "output"; "optim refinement" after the pose refinement (transformer+refine); "root fit",
  // "optim fit", "output" for optim and optim-temporal.
  std::vector<std::pair<std::string, double>> stage_seconds;
};

/// The network with or without the mirror test (paper Sec. 4.3): keypoints [B, K, 3] in the weights' layout,
/// visible [B, K] bool, keypoint_flip [K] the layout's left/right permutation -> (rotations [B, J, 3, 3], betas
/// [B, S]). The mirrored input (x -> -x, left/right swapped) is solved too, its answer mirrored back (SMPL+H
/// joints) and averaged with the first: rotations by SO(3) projection of the sum, betas arithmetically. No grad.
std::pair<at::Tensor, at::Tensor> predict_with_mirror_test(SkelFormer& model, const at::Tensor& keypoints,
                                                           const at::Tensor& visible,
                                                           const std::vector<int64_t>& keypoint_flip,
                                                           bool mirror_test);

class IkSolver {
 public:
  /// Checks compatibility (check_weights_compatible) and prepares the body on `device`.
  IkSolver(LoadedWeights weights, const BodyModel& body, const std::string& weights_path,
           at::Device device = at::kCPU);

  /// keypoints [F, K, 3] metres (NaN allowed where missing), confidence [F, K] in [0, 1], in `layout`.
  SolveResult solve(const at::Tensor& keypoints, const at::Tensor& confidence, const std::string& layout,
                    const SolveOptions& options = {}) const;

  /// The network alone on keypoints already in the weights' layout: [B, K, 3], visible [B, K] bool ->
  /// (rotations [B, J, 3, 3], betas [B, S]), with or without the mirror test. No grad.
  std::pair<at::Tensor, at::Tensor> predict(const at::Tensor& keypoints, const at::Tensor& visible,
                                            bool mirror_test) const;

  const WeightsMeta& meta() const { return weights_.meta; }
  const BodyModel& body() const { return body_; }
  /// The network's mean pose Theta_m [J, 3, 3] (local rotations; the root is the identity).
  const at::Tensor& mean_pose() const { return weights_.model->mean_pose; }

 private:
  using StageClock = std::function<void(const char*)>;  // adds the time since the last call to a stage
  // The network, the root / shape / pose fits (steps 2-5), and transformer+refine's optimisation after them.
  void solve_with_network(const at::Tensor& kp, const at::Tensor& vis, const at::Tensor& weight,
                          const SolveOptions& opt, SolveResult& r, at::Tensor& answer_kp, const StageClock& lap) const;
  // "optim" / "optim-temporal": the root fit from the mean pose, then the optimisation fit.
  void solve_from_mean_pose(const at::Tensor& kp, const at::Tensor& weight, const SolveOptions& opt, SolveResult& r,
                            at::Tensor& answer_kp, const StageClock& lap) const;

  LoadedWeights weights_;
  BodyModel body_;
  BodySubset subset_;
  at::Device device_;
  std::vector<int64_t> keypoint_flip_;
};

}  // namespace skelformer
