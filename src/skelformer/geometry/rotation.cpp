// Rotation conversions, SO(3) projection, geodesic distance and quaternion averaging (see rotation.h).
#include "skelformer/geometry/rotation.h"

#include <torch/torch.h>

#include <Eigen/Dense>
#include <Eigen/SVD>

#include "skelformer/core/check.h"
#include "skelformer/core/tensor_npy.h"

namespace skelformer {
namespace {

using torch::indexing::Ellipsis;
using torch::indexing::Slice;

// Below these squared angles the trigonometric ratios are replaced by their Taylor series (the next term is
// below 1e-13 relative there, so float64 results are unchanged).
constexpr double kSmallAngle2 = 1e-4;
// Relative |xyz|^2 / w^2 below which atan(n/w)/n uses its series.
constexpr double kSmallQuat2 = 1e-8;

void check_last(const at::Tensor& t, int64_t n, const char* name, const char* fn) {
  SF_THROW_IF(!t.defined(), "{}: {} is undefined, expected a tensor [..., {}]", fn, name, n);
  SF_THROW_IF(t.dim() < 1 || t.size(-1) != n, "{}: {} has shape {}, expected [..., {}]", fn, name,
              shape_string(t.sizes()), n);
  SF_THROW_IF(!t.is_floating_point(), "{}: {} must be float32 or float64", fn, name);
}

void check_mat3(const at::Tensor& t, const char* name, const char* fn) {
  SF_THROW_IF(!t.defined(), "{}: {} is undefined, expected a tensor [..., 3, 3]", fn, name);
  SF_THROW_IF(t.dim() < 2 || t.size(-1) != 3 || t.size(-2) != 3, "{}: {} has shape {}, expected [..., 3, 3]",
              fn, name, shape_string(t.sizes()));
  SF_THROW_IF(!t.is_floating_point(), "{}: {} must be float32 or float64", fn, name);
}

at::Tensor comp(const at::Tensor& t, int64_t i) { return t.select(-1, i); }
at::Tensor el(const at::Tensor& R, int64_t i, int64_t j) { return R.select(-2, i).select(-1, j); }

// [..., 9] row-major entries -> [..., 3, 3].
at::Tensor mat_from_entries(std::vector<at::Tensor> e) {
  auto m = torch::stack(e, -1);
  auto sizes = m.sizes().vec();
  sizes.pop_back();
  sizes.push_back(3);
  sizes.push_back(3);
  return m.reshape(sizes);
}

// Determinant of [..., 3, 3] by cofactors (cheaper than LU for tiny matrices).
at::Tensor det3(const at::Tensor& A) {
  return el(A, 0, 0) * (el(A, 1, 1) * el(A, 2, 2) - el(A, 1, 2) * el(A, 2, 1)) -
         el(A, 0, 1) * (el(A, 1, 0) * el(A, 2, 2) - el(A, 1, 2) * el(A, 2, 0)) +
         el(A, 0, 2) * (el(A, 1, 0) * el(A, 2, 1) - el(A, 1, 1) * el(A, 2, 0));
}

at::Tensor normalize_last(const at::Tensor& v) { return v / v.norm(2, -1, true).clamp_min(1e-12); }

// SVD of [N, 3, 3] on the CPU: Eigen's two-sided Jacobi SVD per matrix (in float64), parallel over the batch.
// LibTorch's batched CPU SVD calls LAPACK once per matrix with a large fixed overhead; this is several times
// faster for 3x3. Returns U [N,3,3], S [N,3] (descending), Vh [N,3,3] in M's dtype.
std::tuple<at::Tensor, at::Tensor, at::Tensor> svd3_cpu(const at::Tensor& M) {
  auto Md = M.to(torch::kDouble).contiguous();
  const int64_t n = Md.size(0);
  auto U = torch::empty({n, 3, 3}, Md.options());
  auto S = torch::empty({n, 3}, Md.options());
  auto Vh = torch::empty({n, 3, 3}, Md.options());
  const double* mp = Md.data_ptr<double>();
  double* up = U.data_ptr<double>();
  double* sp = S.data_ptr<double>();
  double* vp = Vh.data_ptr<double>();
  using RowMat = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
  at::parallel_for(0, n, 512, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      Eigen::Map<const RowMat> m(mp + 9 * i);
      Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
      Eigen::Map<RowMat>(up + 9 * i) = svd.matrixU();
      Eigen::Map<RowMat>(vp + 9 * i) = svd.matrixV().transpose();
      Eigen::Map<Eigen::Vector3d>(sp + 3 * i) = svd.singularValues();
    }
  });
  auto dt = M.scalar_type();
  return {U.to(dt), S.to(dt), Vh.to(dt)};
}

std::tuple<at::Tensor, at::Tensor, at::Tensor> svd3(const at::Tensor& M) {
  if (!M.is_cpu() || M.numel() == 0) return torch::linalg_svd(M, /*full_matrices=*/false, c10::nullopt);
  auto sizes = M.sizes().vec();
  auto [U, S, Vh] = svd3_cpu(M.reshape({-1, 3, 3}));
  auto s_sizes = std::vector<int64_t>(sizes.begin(), sizes.end() - 1);
  return {U.view(sizes), S.view(s_sizes), Vh.view(sizes)};
}

// svd_orthogonalize without autograd on the CPU, in one pass per matrix (float64): for det M > 0 the answer is
// M's orthogonal polar factor U V^T, reached by Newton's iteration X <- (g X + X^-T / g) / 2 with determinant
// scaling g = |det X|^(-1/3) (a handful of steps for the near-rotations a network head produces); a matrix with
// det <= 0, or one the iteration does not settle within 12 steps, takes the Jacobi SVD with the sign fix.
at::Tensor so3_project_cpu(const at::Tensor& M) {
  auto Md = M.to(torch::kDouble).contiguous();
  const int64_t n = Md.numel() / 9;
  auto R = torch::empty_like(Md);
  const double* mp = Md.data_ptr<double>();
  double* rp = R.data_ptr<double>();
  using RowMat = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
  at::parallel_for(0, n, 512, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      const RowMat m = Eigen::Map<const RowMat>(mp + 9 * i);
      Eigen::Map<RowMat> out(rp + 9 * i);
      const double scale = m.norm();
      bool done = false;
      if (std::isfinite(scale) && scale > 0 && m.determinant() > 1e-9 * scale * scale * scale) {
        RowMat x = m;
        for (int it = 0; it < 12 && !done; ++it) {
          const double det = x.determinant();
          if (!(det > 0)) break;
          const double g = it < 4 ? std::cbrt(1.0 / det) : 1.0;
          RowMat next = 0.5 * (g * x + x.inverse().transpose() / g);
          done = (next - x).squaredNorm() < 1e-26;
          x = next;
        }
        if (done) out = x;
      }
      if (!done) {
        Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
        Eigen::Matrix3d U = svd.matrixU();
        const Eigen::Matrix3d& V = svd.matrixV();
        if (U.determinant() * V.determinant() < 0) U.col(2) *= -1.0;
        out = U * V.transpose();
      }
    }
  });
  return R.to(M.scalar_type());
}

// Autograd function for svd_orthogonalize; see rotation.h for the derivation of backward.
struct SvdOrthogonalizeFn : public torch::autograd::Function<SvdOrthogonalizeFn> {
  static at::Tensor forward(torch::autograd::AutogradContext* ctx, const at::Tensor& M) {
    auto [U, S, Vh] = svd3(M);
    auto d = torch::where(det3(U) * det3(Vh) < 0, -torch::ones_like(S.select(-1, 0)),
                          torch::ones_like(S.select(-1, 0)));
    auto ones = torch::ones_like(d);
    auto flip = torch::stack({ones, ones, d}, -1);  // [..., 3]
    auto Up = U * flip.unsqueeze(-2);               // scales the last column
    auto Sp = S * flip;
    ctx->save_for_backward({Up, Sp, Vh});
    return torch::matmul(Up, Vh);
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grad_out) {
    auto saved = ctx->get_saved_variables();
    const auto& Up = saved[0];
    const auto& Sp = saved[1];
    const auto& Vh = saved[2];
    const auto& G = grad_out[0];
    auto H = torch::matmul(torch::matmul(Up.transpose(-1, -2), G), Vh.transpose(-1, -2));
    auto sigma = Sp.unsqueeze(-1) + Sp.unsqueeze(-2);
    auto floor = Sp.select(-1, 0).abs().unsqueeze(-1).unsqueeze(-1) * 1e-6 + 1e-12;
    sigma = torch::max(sigma, floor);
    auto K = (H - H.transpose(-1, -2)) / sigma;
    return {torch::matmul(torch::matmul(Up, K), Vh)};
  }
};

}  // namespace

at::Tensor skew_matrix(const at::Tensor& v) {
  check_last(v, 3, "v", "skew_matrix");
  auto x = comp(v, 0), y = comp(v, 1), z = comp(v, 2);
  auto o = torch::zeros_like(x);
  return mat_from_entries({o, -z, y, z, o, -x, -y, x, o});
}

at::Tensor axis_angle_to_matrix(const at::Tensor& aa) {
  check_last(aa, 3, "aa", "axis_angle_to_matrix");
  auto t2 = (aa * aa).sum(-1);
  auto small = t2 < kSmallAngle2;
  auto t2s = torch::where(small, torch::ones_like(t2), t2);  // keeps the unused branch's gradient finite
  auto t = t2s.sqrt();
  auto half = (0.5 * t).sin();
  auto A = torch::where(small, 1.0 - t2 / 6.0 + t2 * t2 / 120.0, t.sin() / t);          // sin t / t
  auto B = torch::where(small, 0.5 - t2 / 24.0 + t2 * t2 / 720.0, 2.0 * half * half / t2s);  // (1-cos t)/t^2
  auto C = 1.0 - B * t2;                                                                     // cos t
  auto x = comp(aa, 0), y = comp(aa, 1), z = comp(aa, 2);
  auto Bxy = B * x * y, Bxz = B * x * z, Byz = B * y * z;
  auto Ax = A * x, Ay = A * y, Az = A * z;
  return mat_from_entries({C + B * x * x, Bxy - Az, Bxz + Ay,  //
                           Bxy + Az, C + B * y * y, Byz - Ax,  //
                           Bxz - Ay, Byz + Ax, C + B * z * z});
}

at::Tensor axis_angle_to_quaternion(const at::Tensor& aa) {
  check_last(aa, 3, "aa", "axis_angle_to_quaternion");
  auto t2 = (aa * aa).sum(-1, true);
  auto small = t2 < kSmallAngle2;
  auto t2s = torch::where(small, torch::ones_like(t2), t2);
  auto t = t2s.sqrt();
  auto w = torch::where(small, 1.0 - t2 / 8.0 + t2 * t2 / 384.0, (0.5 * t).cos());
  auto s = torch::where(small, 0.5 - t2 / 48.0 + t2 * t2 / 3840.0, (0.5 * t).sin() / t);  // sin(t/2)/t
  return torch::cat({w, aa * s}, -1);
}

at::Tensor quaternion_to_axis_angle(const at::Tensor& q_in) {
  check_last(q_in, 4, "q", "quaternion_to_axis_angle");
  auto sign = torch::where(q_in.index({Ellipsis, Slice(0, 1)}) < 0, -torch::ones_like(q_in.index({Ellipsis, Slice(0, 1)})),
                           torch::ones_like(q_in.index({Ellipsis, Slice(0, 1)})));
  auto q = q_in * sign;
  auto w = q.index({Ellipsis, Slice(0, 1)});
  auto xyz = q.index({Ellipsis, Slice(1, 4)});
  auto n2 = (xyz * xyz).sum(-1, true);
  auto small = n2 <= kSmallQuat2 * w * w;
  auto n2s = torch::where(small, torch::ones_like(n2), n2);
  auto ws = torch::where(small, w, torch::ones_like(w));
  auto n = n2s.sqrt();
  // angle / |xyz| = 2 atan2(n, w) / n; series 2/w - 2 n^2 / (3 w^3) when n << w.
  auto f = torch::where(small, 2.0 / ws - 2.0 * n2 / (3.0 * ws * ws * ws), 2.0 * torch::atan2(n, w) / n);
  return xyz * f;
}

at::Tensor quaternion_to_matrix(const at::Tensor& q) {
  check_last(q, 4, "q", "quaternion_to_matrix");
  auto w = comp(q, 0), x = comp(q, 1), y = comp(q, 2), z = comp(q, 3);
  auto s = 2.0 / (q * q).sum(-1);  // normalises non-unit quaternions
  auto xx = x * x, yy = y * y, zz = z * z, xy = x * y, xz = x * z, yz = y * z, wx = w * x, wy = w * y,
       wz = w * z;
  return mat_from_entries({1.0 - s * (yy + zz), s * (xy - wz), s * (xz + wy),  //
                           s * (xy + wz), 1.0 - s * (xx + zz), s * (yz - wx),  //
                           s * (xz - wy), s * (yz + wx), 1.0 - s * (xx + yy)});
}

at::Tensor matrix_to_quaternion(const at::Tensor& R) {
  check_mat3(R, "R", "matrix_to_quaternion");
  auto r00 = el(R, 0, 0), r11 = el(R, 1, 1), r22 = el(R, 2, 2);
  auto r01 = el(R, 0, 1), r10 = el(R, 1, 0), r02 = el(R, 0, 2), r20 = el(R, 2, 0), r12 = el(R, 1, 2),
       r21 = el(R, 2, 1);
  // 4w^2, 4x^2, 4y^2, 4z^2 for a rotation.
  auto t = torch::stack({1.0 + r00 + r11 + r22, 1.0 + r00 - r11 - r22, 1.0 - r00 + r11 - r22,
                         1.0 - r00 - r11 + r22},
                        -1);
  // Candidate k = (row of 4 * q_k * q) / (4 |q_k|); the selected one has t_k >= 1, so the clamp is inactive
  // there and only keeps the unselected candidates finite.
  auto denom = (2.0 * t.clamp_min(0.1).sqrt()).unsqueeze(-1);  // [..., 4, 1]
  auto c0 = torch::stack({comp(t, 0), r21 - r12, r02 - r20, r10 - r01}, -1);
  auto c1 = torch::stack({r21 - r12, comp(t, 1), r10 + r01, r02 + r20}, -1);
  auto c2 = torch::stack({r02 - r20, r10 + r01, comp(t, 2), r21 + r12}, -1);
  auto c3 = torch::stack({r10 - r01, r02 + r20, r21 + r12, comp(t, 3)}, -1);
  auto cand = torch::stack({c0, c1, c2, c3}, -2) / denom;  // [..., 4, 4]
  auto idx = t.argmax(-1, true).unsqueeze(-1);             // [..., 1, 1]
  auto sizes = cand.sizes().vec();
  sizes[sizes.size() - 2] = 1;
  auto q = cand.gather(-2, idx.expand(sizes)).squeeze(-2);
  q = normalize_last(q);
  auto w = q.index({Ellipsis, Slice(0, 1)});
  return q * torch::where(w < 0, -torch::ones_like(w), torch::ones_like(w));
}

at::Tensor matrix_to_axis_angle(const at::Tensor& R) {
  check_mat3(R, "R", "matrix_to_axis_angle");
  return quaternion_to_axis_angle(matrix_to_quaternion(R));
}

at::Tensor rotation_6d_to_matrix(const at::Tensor& r6) {
  check_last(r6, 6, "r6", "rotation_6d_to_matrix");
  auto a1 = r6.index({Ellipsis, Slice(0, 3)});
  auto a2 = r6.index({Ellipsis, Slice(3, 6)});
  auto b1 = normalize_last(a1);
  auto b2 = normalize_last(a2 - (b1 * a2).sum(-1, true) * b1);
  auto b3 = torch::cross(b1, b2, -1);
  return torch::stack({b1, b2, b3}, -1);  // columns
}

at::Tensor matrix_to_rotation_6d(const at::Tensor& R) {
  check_mat3(R, "R", "matrix_to_rotation_6d");
  return torch::cat({R.select(-1, 0), R.select(-1, 1)}, -1);
}

at::Tensor svd_orthogonalize(const at::Tensor& M) {
  check_mat3(M, "M", "svd_orthogonalize");
  if (M.is_cpu() && M.numel() > 0 && !(torch::GradMode::is_enabled() && M.requires_grad()))
    return so3_project_cpu(M);
  return SvdOrthogonalizeFn::apply(M);
}

at::Tensor geodesic_distance(const at::Tensor& R1, const at::Tensor& R2) {
  check_mat3(R1, "R1", "geodesic_distance");
  check_mat3(R2, "R2", "geodesic_distance");
  auto R = torch::matmul(R1, R2.transpose(-1, -2));
  auto c = 0.5 * (el(R, 0, 0) + el(R, 1, 1) + el(R, 2, 2) - 1.0);
  auto vx = el(R, 2, 1) - el(R, 1, 2), vy = el(R, 0, 2) - el(R, 2, 0), vz = el(R, 1, 0) - el(R, 0, 1);
  auto s2 = vx * vx + vy * vy + vz * vz;
  auto pos = s2 > 0;
  auto s = torch::where(pos, torch::where(pos, s2, torch::ones_like(s2)).sqrt(), torch::zeros_like(s2));
  return torch::atan2(0.5 * s, c);
}

at::Tensor rotation_midpoint(const at::Tensor& R1, const at::Tensor& R2) {
  SF_THROW_IF(R1.sizes() != R2.sizes(), "rotation_midpoint: shapes {} and {} differ", shape_string(R1.sizes()),
              shape_string(R2.sizes()));
  auto q1 = matrix_to_quaternion(R1), q2 = matrix_to_quaternion(R2);
  auto sign = torch::where((q1 * q2).sum(-1, true) < 0, -torch::ones({}, q1.options()), torch::ones({}, q1.options()));
  return quaternion_to_matrix(q1 + sign * q2);  // normalised there
}

at::Tensor average_quaternions(const at::Tensor& q, const at::Tensor& weights) {
  check_last(q, 4, "q", "average_quaternions");
  SF_THROW_IF(q.dim() < 2 || q.size(-2) < 1, "average_quaternions: q has shape {}, expected [..., N, 4], N >= 1",
              shape_string(q.sizes()));
  auto qn = normalize_last(q);
  auto wq = qn;
  if (weights.defined()) {
    SF_THROW_IF(weights.dim() != q.dim() - 1 || weights.size(-1) != q.size(-2),
                "average_quaternions: weights have shape {}, expected {} (q's shape without the last 4)",
                shape_string(weights.sizes()), shape_string(q.sizes().slice(0, q.dim() - 1)));
    wq = qn * weights.to(q.dtype()).unsqueeze(-1);
  }
  auto A = torch::matmul(qn.transpose(-1, -2), wq);  // [..., 4, 4] = sum_i w_i q_i q_i^T
  A = 0.5 * (A + A.transpose(-1, -2));
  auto [evals, evecs] = torch::linalg_eigh(A, "L");  // ascending
  auto v = evecs.select(-1, 3);
  auto w = v.index({Ellipsis, Slice(0, 1)});
  return v * torch::where(w < 0, -torch::ones_like(w), torch::ones_like(w));
}

}  // namespace skelformer
