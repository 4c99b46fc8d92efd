// Rotation helpers of the runtime module (rotation3.h).
#include "skelformer/runtime/rotation3.h"

#include <algorithm>
#include <cmath>

namespace skelformer::runtime {

Mat3 axis_angle_to_matrix(const Vec3& aa) {
  const double t2 = aa.squaredNorm();
  double A, B;
  if (t2 < 1e-4) {
    A = 1.0 - t2 / 6.0 + t2 * t2 / 120.0;
    B = 0.5 - t2 / 24.0 + t2 * t2 / 720.0;
  } else {
    const double t = std::sqrt(t2), h = std::sin(0.5 * t);
    A = std::sin(t) / t;
    B = 2.0 * h * h / t2;
  }
  const double C = 1.0 - B * t2, x = aa[0], y = aa[1], z = aa[2];
  Mat3 R;
  R << C + B * x * x, B * x * y - A * z, B * x * z + A * y,  //
      B * x * y + A * z, C + B * y * y, B * y * z - A * x,   //
      B * x * z - A * y, B * y * z + A * x, C + B * z * z;
  return R;
}

Vec3 matrix_to_axis_angle(const Mat3& R) {
  const Eigen::Vector4d q = rotation_quaternion(R);
  const double w = q[0];
  const Vec3 xyz = q.tail<3>();
  const double n2 = xyz.squaredNorm();
  if (n2 <= 1e-8 * w * w) return xyz * (2.0 / w - 2.0 * n2 / (3.0 * w * w * w));
  const double n = std::sqrt(n2);
  return xyz * (2.0 * std::atan2(n, w) / n);
}

Mat3 nearest_rotation(const Mat3& M) {
  // The orthogonal polar factor by Newton's iteration X <- (g X + X^-T / g) / 2 (determinant scaling for the
  // first steps) when det M > 0; otherwise, or when it does not settle, the SVD with the sign fix.
  const double scale = M.norm();
  if (std::isfinite(scale) && scale > 0 && M.determinant() > 1e-9 * scale * scale * scale) {
    Mat3 x = M;
    for (int it = 0; it < 12; ++it) {
      const double det = x.determinant();
      if (!(det > 0)) break;
      const double g = it < 4 ? std::cbrt(1.0 / det) : 1.0;
      const Mat3 next = 0.5 * (g * x + x.inverse().transpose() / g);
      const bool done = (next - x).squaredNorm() < 1e-26;
      x = next;
      if (done) return x;
    }
  }
  Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 U = svd.matrixU();
  if (U.determinant() * svd.matrixV().determinant() < 0) U.col(2) *= -1.0;
  return U * svd.matrixV().transpose();
}

Eigen::Vector4d rotation_quaternion(const Mat3& R) {
  // Shepperd: the candidate row of the largest of 4w^2, 4x^2, 4y^2, 4z^2.
  const double t[4] = {1.0 + R(0, 0) + R(1, 1) + R(2, 2), 1.0 + R(0, 0) - R(1, 1) - R(2, 2),
                       1.0 - R(0, 0) + R(1, 1) - R(2, 2), 1.0 - R(0, 0) - R(1, 1) + R(2, 2)};
  const int m = static_cast<int>(std::max_element(t, t + 4) - t);
  const double a = R(2, 1) - R(1, 2), b = R(0, 2) - R(2, 0), c = R(1, 0) - R(0, 1);
  const double d = R(1, 0) + R(0, 1), e = R(0, 2) + R(2, 0), f = R(2, 1) + R(1, 2);
  Eigen::Vector4d q;
  if (m == 0) q << t[0], a, b, c;
  else if (m == 1) q << a, t[1], d, e;
  else if (m == 2) q << b, d, t[2], f;
  else q << c, e, f, t[3];
  q /= std::max(q.norm(), 1e-12);
  return q[0] < 0 ? Eigen::Vector4d(-q) : q;
}

Mat3 quaternion_rotation(const Eigen::Vector4d& q) {
  const double w = q(0), x = q(1), y = q(2), z = q(3), s = 2.0 / q.squaredNorm();
  Mat3 R;
  R << 1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y),  //
      s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x),   //
      s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y);
  return R;
}

Mat3 rotation_midpoint(const Mat3& R1, const Mat3& R2) {
  const Eigen::Vector4d q1 = rotation_quaternion(R1), q2 = rotation_quaternion(R2);
  return quaternion_rotation(q1.dot(q2) < 0 ? Eigen::Vector4d(q1 - q2) : Eigen::Vector4d(q1 + q2));
}

}  // namespace skelformer::runtime
