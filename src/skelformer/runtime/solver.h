// `skelformer solve` without LibTorch: the trained network (network.h), the root and shape fits and the pose
// refinement (fits.h) on Eigen, for the default settings' path (solver "transformer" on the CPU). The same steps as
// ik/solver.h's IkSolver, which this equals up to float rounding (runtime_test):
//
//   1. the input layout is mapped onto the weights' layout by keypoint name; a keypoint is visible when its
//      confidence > min_confidence and it is finite;
//   2. the network, with the mirror test by default;
//   3. betas: the per-frame betas' mean weighted by visible keypoints, then the sequence's shape fit;
//   4. root fit, shape fit, root fit again;
//   5. pose refinement (adaptive prior unless pose_prior > 0);
//   6. axis-angle poses, each frame's keypoint error, the posed joints.
//
// Why it exists: loading LibTorch costs ~0.65 s before main() (it registers its operators), more than the whole
// start-up budget of `solve` (0.5 s). This path links no LibTorch and starts in a few hundredths of a second.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "skelformer/io/body_arrays.h"
#include "skelformer/runtime/weights_file.h"

namespace skelformer {

/// The settings of the network-and-fits path of `solve` that need no LibTorch types; ik/solver.h's SolveOptions
/// extends them (other solvers, known fingers, the device).
struct SolveSettings {
  bool mirror_test = true;      // average with the mirrored input's answer
  int64_t batch = 1024;         // frames per network call
  bool vertices = false;        // also return posed vertices (LibTorch path only)
  double min_confidence = 0.0;  // visible when confidence > this
  int trans_iterations = 2;     // robust reweighting passes of the shape and root fits
  bool refine_root = true;      // fit the root rotation to the keypoints (else translation only)
  bool fit_shape = true;        // least-squares sequence shape (else the network's mean betas)
  double shape_prior = 3e-3;    // weight of |b - b_network|^2 in the shape fit (m^2 per unit confidence)
  int pose_iterations = 2;      // Levenberg-Marquardt steps of the pose refinement; 0 = the network's pose
  double pose_prior = 0;        // weight of the squared rotation change there (m^2 per rad^2 per unit confidence);
                                // 0 = from the keypoints' noise, estimated per sequence
  bool refine_hands = false;    // refine the finger joints too (else the body's 22 joints)
  /// Throws Error for a value out of range (batch < 1, min_confidence outside [0, 1), ...).
  void validate() const;
};

namespace runtime {

class Network;
class KeypointBody;

struct SolveOutput {
  int64_t frames = 0, joints = 0, betas = 0;
  std::vector<double> poses;            // [F, 3J] axis-angle (AMASS layout)
  std::vector<float> betas_per_frame;   // [F, S] the network's
  std::vector<double> shape;            // [S] the sequence's betas
  std::vector<float> trans;             // [F, 3] metres
  std::vector<float> joint_positions;   // [F, J, 3] metres, world frame
  std::vector<float> keypoint_error;    // [F] mean distance (m) of the answer's keypoints from the visible input; NaN: none
  std::vector<int32_t> visible_count;   // [F]
  double noise_m = -1;                  // keypoint noise estimated by the pose refinement (per-axis sigma, m)
  std::vector<std::pair<std::string, double>> stage_seconds;  // "network", "root fit", "shape fit", "pose refinement", "output"
};

class Solver {
 public:
  /// Checks that the weights fit the body (check_weights_compatible) and builds the network from the file's arrays.
  Solver(const WeightsFile& weights, const BodyArrays& body, const std::string& weights_path);
  ~Solver();
  Solver(const Solver&) = delete;
  Solver& operator=(const Solver&) = delete;

  /// keypoints [F, K, 3] metres (NaN allowed where missing), confidence [F, K] in [0, 1], in `layout`, K =
  /// num_keypoints. Both are taken by value and freed once read: move a long capture's arrays in, so that they are
  /// not held beside the solver's own copies (docs/memory.md).
  SolveOutput solve(std::vector<float> keypoints, std::vector<float> confidence, int64_t num_keypoints,
                    const std::string& layout, const SolveSettings& settings) const;

  const WeightsMeta& meta() const { return meta_; }

 private:
  WeightsMeta meta_;
  std::unique_ptr<Network> network_;
  std::unique_ptr<KeypointBody> body_;
  std::vector<int> keypoint_flip_;
};

}  // namespace runtime
}  // namespace skelformer
