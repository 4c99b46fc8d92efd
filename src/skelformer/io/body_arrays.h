// BodyArrays: an SMPL-family body's arrays as plain row-major float vectors, for code that runs without LibTorch
// (the runtime module's `solve`). The same content and conventions as body/body_model.h's BodyModel: metres, SMPL's
// frame (y up, facing +z, subject's left on +x), the SMPL+H layout for the default body.
//
// The default body's cache file (io/default_body_cache.h) is read here, so that the LibTorch reader and the plain
// one are the same code: read_default_body_cache builds its tensors from these arrays.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace skelformer {

struct BodyArrays {
  std::string name;                // "default", or the file's stem
  std::string gender = "neutral";  // "male" | "female" | "neutral"
  std::string family = "smplh";    // "smpl" | "smplh" | "smplx"
  int64_t V = 0, J = 0, S = 0;     // vertices, joints, shape components
  int64_t P = 0;                   // pose-corrective columns, 9 (J - 1), also when they are all zero
  std::vector<float> v_template;   // [V, 3]     rest vertices for betas = 0
  std::vector<float> shapedirs;    // [V, 3, S]  linear shape basis
  std::vector<float> posedirs;     // [V, 3, P]  pose correctives; EMPTY when every one is zero (the default body)
  std::vector<float> J_regressor;  // [J, V]     rest joints = J_regressor @ (v_template + shapedirs . betas)
  std::vector<float> weights;      // [V, J]     LBS weights
  std::vector<int64_t> faces;      // [F, 3]     triangle vertex indices
  std::vector<int64_t> parents;    // [J]        parents[0] = -1, parents[j] < j

  struct Regressor {
    std::vector<std::string> names;  // [K] the layout's keypoint names
    std::vector<float> matrix;       // [K, V] vertex -> keypoint weights, rows sum to 1
  };
  std::map<std::string, Regressor> keypoint_regressors;  // keyed by layout name ("wholebody65")

  /// Throws Error naming `what` and the array when sizes disagree, parents are out of order or a value is NaN.
  void validate(const std::string& what) const;
};

/// The default body's cache file path (<dir>/default_body_cache_file_name(), see default_body_cache.h), or ""
/// when caching is off (SKELFORMER_CACHE=off) or no directory is known.
std::string default_body_cache_path();
/// "default_body-<key>-v<format>.npz": the key follows the generator's sources, so the name says which body it is.
std::string default_body_cache_file_name();

/// Reads a default body cache file; throws Error naming the file and the array when it is not a complete default
/// body (missing or misshaped array, NaN, wrong family).
BodyArrays read_default_body_cache_arrays(const std::string& path);

}  // namespace skelformer
