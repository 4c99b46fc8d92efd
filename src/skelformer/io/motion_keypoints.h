// A motion's body keypoints as 3D keypoints (`skelformer export --format trc`): the posed body of every frame
// through the body's keypoint regressor of one layout, every keypoint present (confidence 1).
#pragma once

#include <string>

#include "skelformer/body/body_model.h"
#include "skelformer/io/motion_io.h"
#include "skelformer/keypoints/keypoints3d.h"

namespace skelformer {

/// motion (poses, betas, trans; its own world frame) on `body` -> keypoints [F, K, 3] metres in `layout` (one of
/// body.keypoint_regressors; an error lists them otherwise), fps = the motion's.
Keypoints3D motion_keypoints(const MotionSequence& motion, const BodyModel& body, const std::string& layout);

}  // namespace skelformer
