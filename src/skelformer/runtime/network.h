// The skeletal transformer's inference forward pass without LibTorch (plain Eigen, float32): the network of
// ik/skeletal_transformer.h computed from its weights file's arrays, for the torch-free `skelformer solve` path.
//
//   keypoints [B, K, 3] row-major float (metres), visible [B, K] uint8 (0 = occluded: the value is ignored)
//   -> rotations [B, J, 3, 3] row-major local rotations (parent_from_joint; joint 0 in the keypoints' frame),
//      betas [B, S]
//
// Every option the torch forward depends on is reproduced (canonical frame, global rotations, per-joint head and
// FFN, kinematic self-attention bias, any block counts and widths, occlusion key masking with a finite blocked
// logit, post-norm LayerNorms, ReLU, SO(3) projection as ik's svd_orthogonalize, Theta = Theta_m dTheta); the
// results equal LibTorch's to float rounding (network_test.cpp: max |difference| ~1e-5 with the shipped weights).
// Differences, all at rounding level: occluded keys weigh exactly 0 here (LibTorch: their blocked logit gives
// e^-80 = 1.8e-35 of the largest weight); the queries are scaled by 1/sqrt(D) before the logits' product (LibTorch:
// the product); the canonical-frame fit and the rotation algebra after the SO(3) projection run in float64
// (LibTorch: float32 around a float64 projection); sums run in other orders.
//
// Work per call: frames are processed in chunks as [frames * tokens, width] matrix products, attention per
// (frame, head) in cache; one thread (Eigen's own OpenMP GEMM threads are switched off for the call). Input-
// independent parts (the pose decoder's first self-attention, the decoders' first queries) are computed once.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "skelformer/core/npy.h"
#include "skelformer/runtime/aligned_vector.h"
#include "skelformer/runtime/skelformer_options.h"

namespace skelformer::runtime {

class Network {
 public:
  /// Scratch memory of forward(); reusing one per thread avoids reallocating it on every call.
  class Workspace {
   public:
    Workspace();
    ~Workspace();
    Workspace(const Workspace&) = delete;
    Workspace& operator=(const Workspace&) = delete;

   private:
    friend class Network;
    AlignedVector<float> f_;   // float buffers of one chunk
    AlignedVector<double> d_;  // per-frame canonical frames [chunk, 3, 3]
    std::vector<int> i_;     // attention's key list
  };

  /// `arrays`: the weights file's members "model/<name>" with the "model/" prefix removed (<name> is the LibTorch
  /// parameter or buffer name, e.g. "encoder.0.ffn.fc1.weight"); `parents` [J] the output skeleton's kinematic
  /// tree; `what` names the file in errors. Checks every array the options need exists as float32 with the right
  /// shape and finite values, and that there is no other array (Error naming the array and the expected shape).
  Network(const SkelFormerOptions& options, const std::vector<int64_t>& parents,
          const std::map<std::string, NpyArray>& arrays, const std::string& what);
  ~Network();
  Network(const Network&);             // shares the (immutable) weights
  Network& operator=(const Network&);

  /// One thread. keypoints [B, K, 3] row-major float (metres; an occluded keypoint's value is ignored, NaN is
  /// fine), visible [B, K] (0/1) -> rotations [B, J, 3, 3] row-major (local, parent_from_joint), betas [B, S].
  void forward(int64_t B, const float* keypoints, const uint8_t* visible, float* rotations, float* betas) const;
  /// The same with caller-owned scratch memory (one Workspace per thread).
  void forward(int64_t B, const float* keypoints, const uint8_t* visible, float* rotations, float* betas,
               Workspace& workspace) const;

  const SkelFormerOptions& options() const;
  const std::vector<int64_t>& parents() const;
  /// Theta_m [J, 3, 3] row-major local rotations.
  const std::vector<float>& mean_pose() const;

  struct Weights;  // defined in network.cpp

 private:
  std::shared_ptr<const Weights> w_;
};

/// [52]: index of the mirrored SMPL+H joint (left hip <-> right hip, ..., left hand 22..36 <-> right hand
/// 37..51); the same fact table as ik/mirroring.h's smplh_flip_permutation.
const std::vector<int>& smplh_joint_flip();

/// As ik/solver.cpp predict_with_mirror_test, over B frames: keypoints [B, K, 3], visible [B, K] (0/1),
/// keypoint_flip [K] (the layout's flip_permutation) -> rotations [B, J, 3, 3], betas [B, S]. With mirror_test
/// the mirrored input (x -> -x, keypoint k taken from keypoint_flip[k]) is solved too, its rotations mirrored
/// back (SMPL+H joint swap, R -> S R S with S = diag(-1, 1, 1); needs J = 52) and averaged with the first by
/// their geodesic midpoint (= the SO(3) projection of the sum), betas arithmetically. Runs in chunks of 128
/// frames spread over OpenMP threads (dynamic schedule), each chunk single-threaded.
void predict(const Network& net, int64_t B, const float* keypoints, const uint8_t* visible,
             const std::vector<int>& keypoint_flip, bool mirror_test, float* rotations, float* betas);

}  // namespace skelformer::runtime
