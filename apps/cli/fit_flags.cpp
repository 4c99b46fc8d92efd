// FitFlags (fit_flags.h).
#include "fit_flags.h"

namespace skelformer::cli {

void FitFlags::add_to(CLI::App* app) {
  app->add_flag("--no-root-fit", no_root_fit, "keep the network's root rotation (fit the translation only)");
  app->add_flag("--no-shape-fit", no_shape_fit, "use the network's mean betas (no least-squares sequence shape)");
  app->add_option("--shape-prior", shape_prior, "weight of the network's betas in the shape fit (m^2)")
      ->capture_default_str();
  app->add_option("--pose-iterations", pose_iterations, "Levenberg-Marquardt steps fitting the body pose to the "
                  "keypoints (0 = the network's pose)")->capture_default_str();
  app->add_option("--pose-prior", pose_prior, "weight of the network's rotations in that fit (m^2/rad^2; 0 = from the "
                  "estimated keypoint noise)")->capture_default_str();
  app->add_flag("--refine-hands", refine_hands, "refine the finger joints too (noisy finger keypoints: off by default)");
}

void FitFlags::apply(SolveSettings& so) const {
  so.refine_root = !no_root_fit;
  so.fit_shape = !no_shape_fit;
  so.shape_prior = shape_prior;
  so.pose_iterations = pose_iterations;
  so.pose_prior = pose_prior;
  so.refine_hands = refine_hands;
}

}  // namespace skelformer::cli
