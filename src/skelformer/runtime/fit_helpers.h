// Small helpers of the fits (fits.cpp) and the pose refinement (pose_refinement.cpp); internal to sf_runtime.
// The array conversions they use (mat3_from, vec3_from, store) are in rotation3.h.
#pragma once
#include <cstdint>
#include <vector>

#include "skelformer/core/check.h"
#include "skelformer/runtime/keypoint_body.h"
#include "skelformer/runtime/rotation3.h"

namespace skelformer::runtime::fit_detail {

inline void check_frames(int64_t F, const void* rotations, const void* keypoints, const void* weight, const char* fn) {
  SF_THROW_IF(F < 0, "{}: F must be >= 0, got {}", fn, F);
  SF_THROW_IF(F > 0 && (!rotations || !keypoints || !weight), "{}: rotations, keypoints and weight are required", fn);
}

inline void check_betas(const KeypointBody& body, const std::vector<float>& betas, const char* fn) {
  SF_THROW_IF(static_cast<int64_t>(betas.size()) > body.num_betas(), "{}: betas must have <= {} values, got {}", fn,
              body.num_betas(), betas.size());
}

// torch::linspace(0, F - 1, n).round() (round half to even), exactly: n evenly spaced frames of [0, F).
inline std::vector<int64_t> even_frames(int64_t F, int64_t n) {
  std::vector<int64_t> sel(n);
  for (int64_t i = 0; i < n; ++i) {
    if (n == 1) {
      sel[i] = 0;
      continue;
    }
    const int64_t num = (F - 1) * i, den = n - 1, q = num / den, rem = num % den;
    sel[i] = q + ((2 * rem > den || (2 * rem == den && (q & 1))) ? 1 : 0);
  }
  return sel;
}

inline int64_t count_weighted(int64_t K, const float* w) {
  int64_t n = 0;
  for (int64_t k = 0; k < K; ++k) n += w[k] > 0;
  return n;
}

}  // namespace skelformer::runtime::fit_detail
