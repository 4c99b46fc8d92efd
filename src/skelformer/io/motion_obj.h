// SMPL-family motion as a sequence of Wavefront OBJ meshes, one per frame (`skelformer export --format obj`).
// Each frame is the full posed body (shape, pose blend shapes, LBS, translation) as `body pose` writes it
// (io/body_model_io.h's write_obj: metres, 1-based faces), in the motion's own axes (call to_export_frame first
// for +Y up). Files: DIR/<stem>_<frame>.obj, the frame number zero-padded to at least 6 digits.
#pragma once

#include <string>
#include <vector>

#include "skelformer/body/body_model.h"
#include "skelformer/io/motion_io.h"

namespace skelformer {

struct ObjSequenceOptions {
  std::string stem = "frame";
  int64_t batch = 32;  // frames posed at a time
};

/// The file name of frame `f` (no directory).
std::string obj_frame_name(const ObjSequenceOptions& options, int64_t f, int64_t num_frames);

/// Poses every frame of `motion` on `body` and writes DIR/<stem>_<frame>.obj (DIR is created). Returns the paths.
std::vector<std::string> write_obj_sequence(const std::string& dir, const MotionSequence& motion,
                                            const BodyModel& body, const ObjSequenceOptions& options = {});

}  // namespace skelformer
