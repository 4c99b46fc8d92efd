// Mirroring of SMPL+H (52 joints) poses and keypoints (paper Sec. 3.4 and 4.3): the training data's mirrored
// copies and the mirror test at inference.
//
// Mirroring is the mediolateral reflection x -> -x of SMPL's frame (the subject's left is +x) with the left and
// right joints swapped: local rotations R -> S R S (S = diag(-1, 1, 1)) at the swapped joint, points p -> S p at
// the swapped keypoint. It is exact for a left/right-symmetric body.
#pragma once

#include <ATen/Tensor.h>

#include <cstdint>
#include <vector>

namespace skelformer {

constexpr int64_t kSmplhJoints = 52;
constexpr int64_t kSmplhBodyJoints = 22;  // root to wrists; 22..51 are the fingers

/// [52]: index of the mirrored SMPL+H joint (L hip <-> R hip, ..., left hand 22..36 <-> right hand 37..51).
const std::vector<int64_t>& smplh_flip_permutation();

/// rotations [..., J, 3, 3] local -> mirrored [..., J, 3, 3] (J = perm.size()).
at::Tensor mirror_rotations(const at::Tensor& rotations, const std::vector<int64_t>& perm);
/// points [..., N, 3] -> mirrored [..., N, 3]: x negated, point n taken from perm[n].
at::Tensor mirror_points(const at::Tensor& points, const std::vector<int64_t>& perm);
/// The same for a per-point tensor without coordinates (e.g. confidence [..., N]).
at::Tensor permute_points(const at::Tensor& values, const std::vector<int64_t>& perm);

}  // namespace skelformer
