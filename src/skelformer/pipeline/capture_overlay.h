// The capture's overlay: the fitted body drawn over the cameras' own video frames, to check the fit by eye.
//
// For every `every`-th frame t (t = 0, every, 2 every, ...) of the motion and for each camera, the posed SMPL+H
// mesh of frame t (body forward of motion.poses / trans / betas, in the capture's world frame, i.e. before the
// export frame) is projected with the calibrated camera (camera/camera.h: R, t, K and the lens distortion) and
// rasterised over video frame t (render/mesh_render.h render_projected_meshes: shaded, semi-transparent).
// Motion frame t is video frame t (detect reads every video from its first frame). Written into `dir`:
//   <camera>_<frame>.png   camera = the video's stem, frame zero-padded to 6 digits (cam01_000025.png)
//   <camera>.mp4           with `video`: the overlaid frames of that camera at fps / every (OpenCV, mp4v)
#pragma once

#include <string>
#include <vector>

#include "skelformer/body/body_model.h"
#include "skelformer/camera/camera.h"
#include "skelformer/io/motion_io.h"

namespace skelformer {

struct CaptureOverlayOptions {
  int every = 0;       // > 0: every this many frames
  bool video = false;  // also an mp4 per camera
  double alpha = 0.5;  // the mesh's opacity
};

/// Draws the overlays of `motion` on `body` for `videos` (one per camera; matched to the calibration's cameras
/// by name as the triangulation matches them, triangulation/sequence.h match_cameras) into `dir` (created).
/// Returns the files written, PNGs first. Throws Error naming the video when one cannot be read.
std::vector<std::string> write_capture_overlays(const std::vector<Camera>& cameras,
                                                const std::vector<std::string>& videos, const MotionSequence& motion,
                                                const BodyModel& body, const std::string& dir,
                                                const CaptureOverlayOptions& options);

}  // namespace skelformer
