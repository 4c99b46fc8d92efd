// `skelformer synth`'s output folder: a motion rendered by a studio rig (studio.h), with its ground truth.
//
//   calibration.toml              the rig (Pose2Sim / anipose TOML; io/calibration_io.h)
//   <camera>/<frame>.png          one image folder per camera (cam01/000000.png ...; `detect` reads folders)
//   motion.npz                    the motion as rendered: AMASS layout (poses, trans, betas, fps; io/motion_io.h)
//   keypoints3d_<layout>.npz      the body's keypoints for each registered layout its regressors give
//                                 (keypoints/layout.h; io/keypoints3d_io.h)
//   keypoints2d_<layout>.npz      those keypoints projected into every camera (score 1, or missing where behind
//                                 the camera or outside the image; io/keypoints2d_io.h)
// The folder is written as <dir>.partial and renamed to <dir> at the end, so an interrupted run never leaves a
// folder that looks complete; an existing <dir> is an error.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "skelformer/body/body_model.h"
#include "skelformer/io/motion_io.h"
#include "skelformer/keypoints/keypoints2d.h"
#include "skelformer/synth/studio.h"

namespace skelformer {

struct StudioOptions {
  StudioRig rig;
  uint64_t seed = 1;       // the person's colours
  bool images = true;      // false: calibration and ground truth only
};

struct StudioOutput {
  std::vector<Camera> cameras;
  SceneFrame scene;
  std::vector<std::string> files;  // written, relative to the folder (images left out)
  int64_t frames = 0;
  double render_ms_per_image = 0;
};

/// Renders `motion` (poses [F, 156], trans, betas of `body`) through the rig into `dir`. Throws Error when `dir`
/// exists or cannot be written, or the motion does not fit the body.
StudioOutput write_studio(const BodyModel& body, const MotionSequence& motion, const StudioOptions& options,
                          const std::string& dir);

/// The keypoints of `layout` [F, K, 3] (world) projected into every camera: the 2D-keypoint form (score 1, or
/// missing where behind the camera or outside its image).
MultiViewKeypoints2D project_keypoints(const std::vector<Camera>& cameras, const at::Tensor& keypoints,
                                       const std::string& layout, double fps);

}  // namespace skelformer
