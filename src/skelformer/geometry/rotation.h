// Rotation representations and rotation-space operations, batched over any leading dims "...".
//
// Conventions (every function here):
//   - Inputs may be float32 or float64 on any device; outputs keep the input's dtype and device.
//   - Rotation matrices act on column vectors (x' = R x). Quaternions are (w, x, y, z), scalar first.
//   - Axis-angle is the rotation vector (unit axis times angle in radians), as in AMASS / SMPL poses.
//   - All functions are differentiable with finite gradients everywhere, including the identity (angle 0) and
//     half-turns (angle pi), except where the quantity itself is undefined (see each function).
//   - No host synchronisation (.item()) and no per-element loops: branches are tensor selects.
#pragma once

#include <ATen/Tensor.h>

namespace skelformer {

/// Rodrigues' formula. aa [..., 3] radians -> R [..., 3, 3]. Uses Taylor series below 1e-2 rad, so values
/// and gradients are exact at aa = 0.
at::Tensor axis_angle_to_matrix(const at::Tensor& aa);

/// R [..., 3, 3] (a rotation) -> aa [..., 3] with angle in [0, pi]. Goes through matrix_to_quaternion, which
/// picks the best-conditioned of four formulas, so it is accurate near 0 and near pi. At exactly pi the axis
/// sign is arbitrary (both are correct).
at::Tensor matrix_to_axis_angle(const at::Tensor& R);

/// aa [..., 3] -> unit quaternion q [..., 4] (w, x, y, z), w = cos(angle/2) (>= 0 for angles <= pi).
at::Tensor axis_angle_to_quaternion(const at::Tensor& aa);

/// q [..., 4] (w, x, y, z; need not be unit: it is normalised) -> aa [..., 3], angle in [0, pi]
/// (q and -q give the same result).
at::Tensor quaternion_to_axis_angle(const at::Tensor& q);

/// q [..., 4] (w, x, y, z; normalised internally) -> R [..., 3, 3].
at::Tensor quaternion_to_matrix(const at::Tensor& q);

/// R [..., 3, 3] (a rotation) -> unit q [..., 4] (w, x, y, z) with w >= 0. Shepperd's method: the formula built
/// on the largest of 4w^2, 4x^2, 4y^2, 4z^2 is selected per element, so no division by a small number.
at::Tensor matrix_to_quaternion(const at::Tensor& R);

/// r6 [..., 6] = (first column, second column) of a matrix -> R [..., 3, 3] by Gram-Schmidt (Zhou et al. 2019):
/// b1 = a1/|a1|, b2 = normalise(a2 - (b1.a2) b1), b3 = b1 x b2; R = [b1 b2 b3] (columns).
at::Tensor rotation_6d_to_matrix(const at::Tensor& r6);

/// R [..., 3, 3] -> r6 [..., 6] = (R[:,0], R[:,1]) i.e. (R00, R10, R20, R01, R11, R21).
at::Tensor matrix_to_rotation_6d(const at::Tensor& R);

/// Special-orthogonal projection (paper Eq. 1): M [..., 3, 3] = U S V^T -> R = U diag(1, 1, det(U V^T)) V^T,
/// the rotation closest to M in the Frobenius norm (det +1 even when M is a reflection).
///
/// Gradients: a custom autograd function, not LibTorch's SVD backward (which divides by s_i^2 - s_j^2 and blows
/// up for repeated singular values, e.g. near-rotation inputs). With M = U' S' V^T, U' = U diag(1,1,d),
/// S' = diag(s1, s2, d s3), d = det(U V^T), the differential is dR = U' W V^T with
///   W_ij = (X_ij - X_ji) / (s'_i + s'_j),  X = U'^T dM V,
/// so backward is  dL/dM = U' [ (H - H^T) / (s'_i + s'_j) ] V^T,  H = U'^T (dL/dR) V, diagonal zero.
/// The denominators are sums (>= 0 by the SVD ordering), clamped below at 1e-6 * s1 (+1e-12 absolute); they
/// vanish only where the projection itself is discontinuous (rank <= 1 M, or s2 = s3 with det < 0).
/// First-order gradients only (no double backward).
at::Tensor svd_orthogonalize(const at::Tensor& M);

/// Geodesic angle (paper Eq. 3) between rotations: R1, R2 [..., 3, 3] (broadcastable) -> [...] radians in
/// [0, pi]. Computed as atan2(|vee(R - R^T)| / 2, (tr R - 1) / 2) with R = R1 R2^T, which is accurate near 0
/// and pi (where the acos of Eq. 3 loses precision and has an infinite derivative). The gradient is finite
/// everywhere; at R1 == R2 exactly (and at exactly pi) it is the zero subgradient.
at::Tensor geodesic_distance(const at::Tensor& R1, const at::Tensor& R2);

/// The chordal mean of two rotations, argmin_R |R - R1|^2 + |R - R2|^2 = svd_orthogonalize(R1 + R2), which for
/// two rotations is their geodesic midpoint: normalise(q1 + s q2) with s = sign(q1 . q2). Elementwise, so much
/// faster than a batched SVD. R1, R2 [..., 3, 3] -> [..., 3, 3]. Undefined where the two are exactly pi apart
/// (the mean is not unique; the result is then one of the candidates). No gradient guarantees.
at::Tensor rotation_midpoint(const at::Tensor& R1, const at::Tensor& R2);

/// Weighted quaternion average (Markley, Cheng, Crassidis, Oshman 2007): the eigenvector of the largest
/// eigenvalue of sum_i w_i q_i q_i^T. q [..., N, 4] (w, x, y, z; normalised internally), weights [..., N]
/// (>= 0; undefined = uniform) -> [..., 4] unit, w >= 0. Invariant to the sign of each q_i.
at::Tensor average_quaternions(const at::Tensor& q, const at::Tensor& weights = {});

/// Skew-symmetric cross-product matrix: v [..., 3] -> [v]x [..., 3, 3].
at::Tensor skew_matrix(const at::Tensor& v);

}  // namespace skelformer
