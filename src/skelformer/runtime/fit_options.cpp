// The fits' options (fit_options.h).
#include "skelformer/runtime/fit_options.h"

#include "skelformer/core/check.h"

namespace skelformer {

void RootFitOptions::validate() const {
  SF_THROW_IF(batch < 1 || reweightings < 0 || !(inlier_m > 0),
              "fit_root: batch >= 1, reweightings >= 0 and inlier_m > 0 expected");
}

void ShapeFitOptions::validate() const {
  SF_THROW_IF(!(prior > 0), "shape fit: prior must be > 0, got {}", prior);
  SF_THROW_IF(max_frames < 1, "shape fit: max_frames must be >= 1, got {}", max_frames);
  SF_THROW_IF(reweightings < 0 || !(inlier_m > 0), "shape fit: reweightings >= 0 and inlier_m > 0 expected");
}

void PoseRefineOptions::validate(int64_t num_joints) const {
  SF_THROW_IF(iterations < 0, "pose refinement: iterations must be >= 0, got {}", iterations);
  SF_THROW_IF(!(prior > 0) && !adaptive_prior, "pose refinement: prior must be > 0, got {}", prior);
  SF_THROW_IF(adaptive_prior && !(rotation_sigma > 0 && noise_floor_m > 0 && probe_prior > 0 && probe_frames >= 1),
              "pose refinement: rotation_sigma, noise_floor_m, probe_prior > 0 and probe_frames >= 1 expected");
  SF_THROW_IF(joints < 1 || joints > num_joints, "pose refinement: joints must be in [1, {}], got {}", num_joints,
              joints);
  SF_THROW_IF(!(inlier_m > 0) || batch < 1 || min_keypoints < 0 || !(damping >= 0),
              "pose refinement: inlier_m > 0, batch >= 1, min_keypoints >= 0 and damping >= 0 expected");
}

}  // namespace skelformer
