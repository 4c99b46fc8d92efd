// Writing what the LibTorch-free `solve` computed (solver.h's SolveOutput), in the two formats of `solve --out`:
// the IK results npz (docs/formats.md; the AMASS keys poses [F, 156] float64, trans [F, 3] float64, betas [S]
// float64, mocap_framerate, gender "neutral", and betas_per_frame [F, S], joints [F, J, 3], keypoint_error [F]
// float32, as io/motion_io.h's write_amass_npz writes them) or JSON (one object: mocap_framerate, gender, frames,
// poses, betas, betas_per_frame, trans, joints (rows of J * 3), keypoint_error with null for NaN).
// Both are written atomically: a failure leaves no file at `path`.
#pragma once

#include <string>

#include "skelformer/runtime/solver.h"

namespace skelformer::runtime {

void write_results_npz(const std::string& path, const SolveOutput& r, double fps);
void write_results_json(const std::string& path, const SolveOutput& r, double fps);

}  // namespace skelformer::runtime
