// The synthetic studio: a clothed-looking body moving in a room, seen by a ring of calibrated cameras, with the
// ground truth that made it. Used to test the capture stages against known answers and to learn the keypoint
// regressor that matches a 2D detector (regressor_fit.h).
//
//   person_colors   the body's vertices coloured as a person (skin, hair, eyes, mouth, shirt, trousers, shoes),
//                   from the skinning weights and the rest-pose face keypoints; a palette drawn from a seed
//   procedural_motion  a few built-in motions (idle, walk, squat, wave) for use without any data
//   scene_frame     a motion's up axis, floor height and centre, from its posed joints and vertices
//   ring_cameras    N cameras on a circle around the scene's centre, all looking at one point above the floor
//   render_studio_frame  one frame of the scene (body + floor + backdrop) as a camera sees it
//
// Frames and units: the motion's own world frame (metres), whatever its up axis; cameras in the project's model
// (camera/camera.h), without lens distortion unless the caller adds it.
#pragma once

#include <ATen/Tensor.h>

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

#include "skelformer/body/body_model.h"
#include "skelformer/camera/camera.h"
#include "skelformer/io/motion_io.h"
#include "skelformer/render/camera_render.h"

namespace skelformer {

/// [V, 3] float RGB in [0, 1] per vertex of `body` (SMPL+H joint order; the face features need the body's
/// "wholebody65" regressor, without it the head is skin and hair only). Different seeds give different skin,
/// hair and clothing colours.
at::Tensor person_colors(const BodyModel& body, uint64_t seed);

/// Names of the built-in motions, and one of them: poses [F, 156] axis-angle, trans [F, 3] in a y-up frame
/// (the body's rest frame: facing +z), betas zero, fps as given. The root turns slowly so that every camera
/// sees the body from several sides. Throws Error listing the names for an unknown one.
std::vector<std::string> procedural_motion_names();
MotionSequence procedural_motion(const std::string& name, int64_t frames, double fps);

struct SceneFrame {
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();  // the world axis (signed) nearest to pelvis -> neck on average
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // the mean root position, moved down onto the floor
  double floor = 0;  // the lowest vertex along `up` over the whole motion (metres)
};

/// joints [F, J, 3] and vertices [F, V, 3] of a posed motion (world) -> its up axis, floor and centre.
SceneFrame scene_frame(const at::Tensor& joints, const at::Tensor& vertices);

struct StudioRig {
  int cameras = 4;
  double distance = 3.5;     // radius of the ring (metres, horizontal)
  double height = 1.5;       // camera height above the floor
  double aim_height = 0.9;   // height above the floor of the point every camera looks at
  double start_deg = 0;      // azimuth of the first camera about `up`, from the scene's +forward axis
  int width = 1280, height_px = 720;
  double fov_y_deg = 50;     // vertical field of view
  void validate() const;
};

/// The ring of rig.cameras cameras named cam01, cam02, ... evenly spaced in azimuth, pinhole (no distortion).
std::vector<Camera> ring_cameras(const StudioRig& rig, const SceneFrame& scene);

/// One studio image: the posed body (vertices [V, 3], world) in `colors`, a floor disc under it (radius just
/// inside the ring), the backdrop; rendered through `cam` at its resolution.
RenderResult render_studio_frame(const at::Tensor& vertices, const at::Tensor& faces, const at::Tensor& colors,
                                 const Camera& cam, const SceneFrame& scene, double floor_radius);

}  // namespace skelformer
