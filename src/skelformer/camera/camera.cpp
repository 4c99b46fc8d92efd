#include "skelformer/camera/camera.h"

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <cmath>
#include <limits>

#include "skelformer/core/check.h"

namespace skelformer {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}

void Camera::validate(const std::string& context) const {
  const std::string who = context.empty() ? "camera '" + name + "'" : context + ": camera '" + name + "'";
  SF_THROW_IF(!K.allFinite(), "{}: 'matrix' (the intrinsics) is not finite", who);
  SF_THROW_IF(!R.allFinite(), "{}: 'rotation' is not finite", who);
  SF_THROW_IF(!t.allFinite(), "{}: 'translation' is not finite", who);
  SF_THROW_IF(K(0, 0) <= 0 || K(1, 1) <= 0, "{}: focal lengths must be positive (fx = {}, fy = {})", who, K(0, 0), K(1, 1));
  SF_THROW_IF(K(1, 0) != 0 || K(2, 0) != 0 || K(2, 1) != 0 || K(2, 2) != 1,
              "{}: intrinsic matrix must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]]", who);
  SF_THROW_IF((R * R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-5 || R.determinant() < 0,
              "{}: rotation is not a proper rotation matrix (|R R^T - I| = {}, det = {})", who,
              (R * R.transpose() - Eigen::Matrix3d::Identity()).norm(), R.determinant());
  for (double d : dist) SF_THROW_IF(!std::isfinite(d), "{}: 'distortions' (the distortion coefficients) are not finite", who);
  if (fisheye)
    SF_THROW_IF(dist.size() > 4, "{}: fisheye distortion takes at most 4 coefficients (k1..k4), got {}", who, dist.size());
  else
    SF_THROW_IF(dist.size() > 8, "{}: distortion takes at most 8 coefficients (k1 k2 p1 p2 k3 k4 k5 k6), got {}; "
                "thin-prism and tilt terms are not supported", who, dist.size());
  SF_THROW_IF(width < 0 || height < 0, "{}: negative image size", who);
}

Matrix34d Camera::projection_matrix() const {
  Matrix34d Rt;
  Rt.leftCols<3>() = R;
  Rt.col(3) = t;
  return K * Rt;
}

Eigen::Vector3d Camera::center() const { return -R.transpose() * t; }

bool Camera::has_distortion() const {
  for (double d : dist)
    if (d != 0.0) return true;
  return false;
}

Eigen::Vector2d Camera::distort_normalized(const Eigen::Vector2d& ab) const {
  auto c = [&](size_t i) { return i < dist.size() ? dist[i] : 0.0; };
  const double a = ab.x(), b = ab.y();
  if (fisheye) {
    const double r = std::sqrt(a * a + b * b);
    if (r < 1e-15) return ab;
    const double th = std::atan(r), th2 = th * th;
    const double thd = th * (1 + th2 * (c(0) + th2 * (c(1) + th2 * (c(2) + th2 * c(3)))));
    return ab * (thd / r);
  }
  const double r2 = a * a + b * b;
  const double num = 1 + r2 * (c(0) + r2 * (c(1) + r2 * c(4)));
  const double den = 1 + r2 * (c(5) + r2 * (c(6) + r2 * c(7)));
  const double radial = num / den;
  const double p1 = c(2), p2 = c(3);
  return {a * radial + 2 * p1 * a * b + p2 * (r2 + 2 * a * a), b * radial + p1 * (r2 + 2 * b * b) + 2 * p2 * a * b};
}

Eigen::Vector2d Camera::undistort_normalized(const Eigen::Vector2d& target) const {
  if (!has_distortion() || !target.allFinite()) return target;
  if (fisheye) {
    auto c = [&](size_t i) { return i < dist.size() ? dist[i] : 0.0; };
    const double rd = target.norm();
    if (rd < 1e-15) return target;
    double th = rd;  // solve thd(th) = rd by Newton
    for (int it = 0; it < 30; ++it) {
      const double t2 = th * th;
      const double f = th * (1 + t2 * (c(0) + t2 * (c(1) + t2 * (c(2) + t2 * c(3))))) - rd;
      const double df = 1 + t2 * (3 * c(0) + t2 * (5 * c(1) + t2 * (7 * c(2) + t2 * 9 * c(3))));
      const double step = f / df;
      th -= step;
      if (std::abs(step) < 1e-14) break;
    }
    if (!(th >= 0 && th < M_PI / 2)) return {kNaN, kNaN};
    return target * (std::tan(th) / rd);
  }
  // Newton on distort(x) = target with a finite-difference Jacobian (2x2), from the undistorted guess.
  Eigen::Vector2d x = target;
  for (int it = 0; it < 30; ++it) {
    const Eigen::Vector2d f = distort_normalized(x) - target;
    if (f.norm() < 1e-13) break;
    const double h = 1e-7;
    Eigen::Matrix2d J;
    J.col(0) = (distort_normalized(x + Eigen::Vector2d(h, 0)) - distort_normalized(x - Eigen::Vector2d(h, 0))) / (2 * h);
    J.col(1) = (distort_normalized(x + Eigen::Vector2d(0, h)) - distort_normalized(x - Eigen::Vector2d(0, h))) / (2 * h);
    if (std::abs(J.determinant()) < 1e-12) return {kNaN, kNaN};
    x -= J.inverse() * f;
    if (!x.allFinite()) return {kNaN, kNaN};
  }
  return x;
}

Eigen::Vector2d Camera::project(const Eigen::Vector3d& X, bool apply_distortion) const {
  const Eigen::Vector3d xc = R * X + t;
  if (!(xc.z() > 0)) return {kNaN, kNaN};
  Eigen::Vector2d ab(xc.x() / xc.z(), xc.y() / xc.z());
  if (apply_distortion) ab = distort_normalized(ab);
  return {K(0, 0) * ab.x() + K(0, 1) * ab.y() + K(0, 2), K(1, 1) * ab.y() + K(1, 2)};
}

namespace {
Eigen::Vector2d pixel_to_normalized(const Eigen::Matrix3d& K, const Eigen::Vector2d& px) {
  const double b = (px.y() - K(1, 2)) / K(1, 1);
  const double a = (px.x() - K(0, 2) - K(0, 1) * b) / K(0, 0);
  return {a, b};
}
}  // namespace

Eigen::Vector2d Camera::undistort_pixel(const Eigen::Vector2d& px) const {
  if (!has_distortion() || !px.allFinite()) return px;
  const Eigen::Vector2d ab = undistort_normalized(pixel_to_normalized(K, px));
  return {K(0, 0) * ab.x() + K(0, 1) * ab.y() + K(0, 2), K(1, 1) * ab.y() + K(1, 2)};
}

void Camera::ray(const Eigen::Vector2d& px, Eigen::Vector3d* origin, Eigen::Vector3d* direction) const {
  const Eigen::Vector2d ab = undistort_normalized(pixel_to_normalized(K, px));
  *origin = center();
  *direction = (R.transpose() * Eigen::Vector3d(ab.x(), ab.y(), 1.0)).normalized();
}

void project_points(const Camera& cam, const double* points, int64_t n, double* pixels, bool apply_distortion) {
  for (int64_t i = 0; i < n; ++i) {
    const Eigen::Vector2d p = cam.project(Eigen::Vector3d(points[3 * i], points[3 * i + 1], points[3 * i + 2]), apply_distortion);
    pixels[2 * i] = p.x();
    pixels[2 * i + 1] = p.y();
  }
}

void undistort_pixels(const Camera& cam, const double* pixels, int64_t n, double* out) {
  for (int64_t i = 0; i < n; ++i) {
    const Eigen::Vector2d p = cam.undistort_pixel(Eigen::Vector2d(pixels[2 * i], pixels[2 * i + 1]));
    out[2 * i] = p.x();
    out[2 * i + 1] = p.y();
  }
}

Eigen::Matrix3d rodrigues_to_matrix(const Eigen::Vector3d& r) {
  const double angle = r.norm();
  if (angle < 1e-12) {  // first order: I + [r]x
    Eigen::Matrix3d S;
    S << 0, -r.z(), r.y(), r.z(), 0, -r.x(), -r.y(), r.x(), 0;
    return Eigen::Matrix3d::Identity() + S;
  }
  return Eigen::AngleAxisd(angle, r / angle).toRotationMatrix();
}

Eigen::Vector3d matrix_to_rodrigues(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.axis() * aa.angle();
}

int find_camera(const std::vector<Camera>& cams, const std::string& name) {
  for (size_t i = 0; i < cams.size(); ++i)
    if (cams[i].name == name) return static_cast<int>(i);
  return -1;
}

}  // namespace skelformer
