// The capture's scene: the world's up direction and the floor, estimated from the calibration and the
// triangulated keypoints (or given), for the export stage.
//
// `--up auto`:
//   cameras  each camera's up direction in the world is R^T (0, -1, 0) (image y points down); their mean,
//            normalised (mounted cameras are upright, tilted up or down, and the tilts of a ring of cameras
//            cancel);
//   body     the mean over frames of the unit vector from the feet (ankles, heels, toes) to the head (nose,
//            eyes, ears, head top) of the triangulated keypoints;
//   both are averaged when they agree within 30 degrees (else the cameras win, with a warning), and the result
//   is snapped to the nearest world axis (+-x, +-y, +-z) when it is within 15 degrees of it: calibrations
//   nearly always put the floor on a coordinate plane, and then the exact axis is the better answer.
// `--up +z` (or -z, +x, -x, +y, -y) sets it.
//
// Floor: the height along `up` of the feet's lowest keypoints (per frame the lowest heel / toe point, ankles
// when the feet have none), the 5th percentile over frames (a jump or a few bad points do not lift or sink it).
// Heel and toe keypoints sit a few centimetres above the sole. Without the floor estimate (`--no-floor`) the
// floor height is 0 (the world origin's plane).
#pragma once

#include <ATen/Tensor.h>

#include <string>
#include <vector>

#include "skelformer/camera/camera.h"
#include "skelformer/keypoints/keypoints3d.h"

namespace skelformer {

/// What the export stage receives: a world up vector and a floor height along it (metres). Mapping the motion
/// to a Y-up frame with the floor at 0 is one rotation and one shift of the root built from these.
struct CaptureScene {
  at::Tensor up;               // [3] float64, unit, world frame
  double floor_height = 0.0;   // metres along `up` (0 with floor estimation off)
  bool floor_estimated = false;
  std::string up_source;       // "cameras + body, snapped to +z", "--up -y", ...
  // The estimates behind `up` (undefined when not available), for the summary.
  at::Tensor camera_up, body_up;
};

/// The cameras' mean up direction (unit [3] float64); undefined without cameras.
at::Tensor camera_up_direction(const std::vector<Camera>& cameras);
/// The mean feet-to-head direction of the keypoints (unit [3] float64); undefined when fewer than 3 frames
/// have both head and feet keypoints (the layout's names decide which those are).
at::Tensor body_up_direction(const Keypoints3D& keypoints);
/// The floor height along `up` (see above); NaN when no frame has a foot keypoint.
double floor_height_along(const Keypoints3D& keypoints, const at::Tensor& up);

/// `up_flag`: "auto" or an axis. `estimate_floor`: false -> floor_height 0.
CaptureScene estimate_capture_scene(const std::vector<Camera>& cameras, const Keypoints3D& keypoints,
                                    const std::string& up_flag, bool estimate_floor);

/// "+z" when `up` is exactly a world axis, else "(0.02, -0.15, 0.99)".
std::string format_direction(const at::Tensor& up);

}  // namespace skelformer
