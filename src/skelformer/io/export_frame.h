// The export frame: a rigid change of axes from a motion's world (the capture's calibration frame, often Z up) to
// the frame that animation files expect (glTF and BVH: +Y up, metres), applied before a motion is exported.
//
//   p_export = E p_world + o
//
//   E  the shortest-arc rotation that takes the motion's up direction u to +Y (axis u x Y, angle acos(u.Y)), so
//      no turn about the vertical is added and the subject's heading is kept (for u = -Y, where the shortest arc
//      is not unique: 180 degrees about X). For the axis choices:
//        u = +y: identity           u = +z: (x, y, z) -> (x, z, -y)     u = +x: (x, y, z) -> (-y, x, z)
//        u = -y: (x, -y, -z)        u = -z: (x, -z, y)                  u = -x: (y, -x, z)
//   o  (0, -h, 0) with the floor shift on: h = the lowest height (export y) of a foot joint (left/right ankle and
//      foot) over the whole sequence, so that joint touches y = 0; otherwise zero.
//
// The up direction is given (`+x` ... `-z`) or estimated (`auto`): the mean over frames of the unit
// pelvis -> neck direction of the body's FK joints. Within `snap_degrees` of an axis it is snapped to that axis,
// otherwise it is used as it is (a tilted calibration); ExportFrame::describe() says which, for the log.
//
// On a motion (to_export_frame): only the root changes. The root rotation becomes E R_0 and the root joint's
// world position E (J_0 + trans) + o, i.e. trans' = E (J_0 + trans) + o - J_0 with J_0 = J(betas)[0]; every local
// joint rotation is unchanged, so FK on the exported motion gives E x + o for every joint x of the original.
#pragma once

#include <ATen/Tensor.h>

#include <array>
#include <string>
#include <vector>

#include "skelformer/body/body_model.h"
#include "skelformer/io/motion_io.h"

namespace skelformer {

struct ExportFrameOptions {
  std::string up = "auto";    // "auto" or "+x" | "-x" | "+y" | "-y" | "+z" | "-z" (a missing sign means +)
  bool floor = true;          // shift the lowest foot joint over the sequence to y = 0
  double snap_degrees = 10.0; // auto: snap the estimate to an axis within this angle
};

struct ExportFrame {
  at::Tensor rotation;                   // [3, 3] float64 E (export_from_world)
  std::array<double, 3> offset{};        // o (metres, export frame)
  std::array<double, 3> up{0, 1, 0};     // u, the world up direction used (unit)
  std::string up_source = "given";       // "given" | "auto (snapped to +z)" | "auto (not snapped)" | ...
  double estimate_angle_degrees = 0.0;   // auto: the angle between the estimate and the axis it was snapped to
                                         // (or the nearest axis when not snapped)
  bool floor = false;                    // whether o holds a floor shift
  /// One line for the log: the up direction, how it was chosen, the floor shift.
  std::string describe() const;
};

/// "+x" ... "-z" (also "x", "y", "z") -> the unit axis; anything else is an Error naming `what` and the value.
std::array<double, 3> parse_up_axis(const std::string& text, const std::string& what);

/// The shortest-arc rotation [3, 3] float64 taking the unit vector `up` (normalised here; must not be zero) to +Y.
at::Tensor up_to_y_rotation(const std::array<double, 3>& up);

/// The export frame of a motion given by its world joints [F, J, 3] (metres) and the joint names [J] (the body
/// family's: `pelvis`, `neck` and the foot joints `left_ankle`, `right_ankle`, `left_foot`, `right_foot` are
/// used; a missing one is an Error). F >= 1; non-finite joints are an Error.
ExportFrame export_frame_from_joints(const at::Tensor& joints, const std::vector<std::string>& names,
                                     const ExportFrameOptions& options);

/// The export frame of a sequence on `body` (its FK joints, without vertices, are computed here).
ExportFrame export_frame_for_motion(const MotionSequence& motion, const BodyModel& body,
                                    const ExportFrameOptions& options);

/// points [..., 3] world -> export frame (E p + o), float64.
at::Tensor apply_export_frame(const ExportFrame& frame, const at::Tensor& points);

/// The sequence moved into the export frame (see the header comment): poses' root rows and trans change; joints
/// and vertices, when present, are mapped as points; everything else is copied.
MotionSequence to_export_frame(const MotionSequence& motion, const BodyModel& body, const ExportFrame& frame);

}  // namespace skelformer
