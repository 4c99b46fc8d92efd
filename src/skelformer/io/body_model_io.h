// SMPL-family body-model files (.npz) <-> BodyModel.
//
// Reads SMPL (24 joints), SMPL+H (52) and SMPL-X (55) npz files with the arrays
//   v_template [V,3], shapedirs [V,3,S], posedirs [V,3,9(J-1)], J_regressor [J,V] (dense), weights [V,J],
//   kintree_table [2,J] (row 0 = parents, root any negative or >= J value, e.g. 2^32-1), f [F,3] (any int type)
// plus optional kpreg_<layout> [K,V] / kpnames_<layout> [K] (keypoint regressors) and gender (string).
// Floats of any width become float32. Other members (hand PCA, landmarks ...) are ignored.
//   - Family: from J (rows of J_regressor / columns of weights): 24 SMPL, 52 SMPL+H, 55 SMPL-X.
//   - Shape: every component is kept (SMPL+H: 16). SMPL-X's shapedirs also hold expression directions after the
//     body ones (400 = 300 body + 100 expression in v1.1, 20 = 10 + 10 in v1.0, as SMPL-X's own loader splits
//     them): the body components are kept and the expression components dropped (logged). This project models
//     no face, so expressions have no parameter.
//   - Gender: the file's `gender` string, else "female" / "male" / "neutral" in the file or folder name, else
//     the hint, else "neutral".
// Errors name the file and the missing or misshaped array with expected and actual shapes.
//
// write_body_model_npz writes the SMPL+H layout that human_body_prior / AMASS (np.load + these keys) and SMPL-X's
// SMPLH class read: v_template, shapedirs, posedirs, J_regressor, weights (float32: exact for the
// model's float32 arrays, half the size of float64; the loaders cast to their dtype),
// kintree_table int64 [2,J] (root parent -1), f uint32, gender, bs_style "lbs", bs_type "lrotmin",
// hands_componentsl/r = identity [45,45] and hands_meanl/r = zeros [45] (a no-op hand PCA, so loaders that
// always read them work; only for 52-joint models), and kpreg_<layout> float32 / kpnames_<layout> strings.
//
// Also here, for `skelformer body pose` / `body demo` / `render body`: AMASS-layout pose files read as they are
// stored (betas undefined when absent, poses not converted; io/motion_io.h is the validated MotionSequence
// reader/writer of the IK results contract), and a Wavefront OBJ mesh writer.
#pragma once

#include <ATen/Tensor.h>

#include <string>

#include "skelformer/body/body_model.h"

namespace skelformer {

/// "" or "default" -> the open default body (read from the per-machine cache, generated when it is missing:
/// default_body_cache.h; then kept for the process); otherwise a path to an npz file (read_body_model_npz).
BodyModel load_body_model(const std::string& name_or_path);

/// Reads and validates an SMPL / SMPL+H / SMPL-X npz (see above). `gender_hint` is used when neither the file
/// nor its name says the gender.
BodyModel read_body_model_npz(const std::string& path, const std::string& gender_hint = "");

/// Writes `m` (any device) atomically in the SMPL+H npz layout (see above).
void write_body_model_npz(const BodyModel& m, const std::string& path);

/// Writes a triangle mesh as Wavefront OBJ (atomically): vertices [V, 3] metres (9 significant digits, so
/// float32 values round-trip), faces [F, 3] 0-based (written 1-based).
void write_obj(const std::string& path, const at::Tensor& vertices, const at::Tensor& faces);

}  // namespace skelformer
