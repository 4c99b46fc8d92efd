// Rotation helpers of the runtime module (double, row-major conventions of geometry/rotation.h: a rotation acts on
// column vectors, axis-angle is the rotation vector): the plain-Eigen counterparts of geometry/rotation.h's
// LibTorch functions that the network (network.cpp) and the fits (fits.cpp) need.
#pragma once

#include <Eigen/Dense>

namespace skelformer::runtime {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

/// A row-major float [3, 3] / [3] array as double, and back.
inline Mat3 mat3_from(const float* p) {
  Mat3 m;
  m << p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8];
  return m;
}
inline void store(const Mat3& m, float* p) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) p[r * 3 + c] = static_cast<float>(m(r, c));
}
inline Vec3 vec3_from(const float* p) { return Vec3(p[0], p[1], p[2]); }

/// Rodrigues: axis-angle [3] -> rotation, with the Taylor series below 1e-2 rad.
Mat3 axis_angle_to_matrix(const Vec3& aa);
/// Rotation -> axis-angle with angle in [0, pi] (through the quaternion, accurate near 0 and pi).
Vec3 matrix_to_axis_angle(const Mat3& R);
/// The rotation nearest to M in the Frobenius norm, det +1, as geometry/rotation.h's svd_orthogonalize computes it
/// without autograd: for det M > 0 Newton's iteration to the polar factor with determinant scaling; otherwise, or
/// without convergence in 12 steps, the SVD U diag(1, 1, det(U V^T)) V^T.
Mat3 nearest_rotation(const Mat3& M);
/// Unit quaternion (w, x, y, z) with w >= 0 of a rotation (Shepperd's method, as matrix_to_quaternion).
Eigen::Vector4d rotation_quaternion(const Mat3& R);
/// The rotation of a quaternion (w, x, y, z) that need not be unit.
Mat3 quaternion_rotation(const Eigen::Vector4d& q);
/// geometry's rotation_midpoint: the geodesic midpoint of two rotations, = nearest_rotation(R1 + R2).
Mat3 rotation_midpoint(const Mat3& R1, const Mat3& R2);

}  // namespace skelformer::runtime
