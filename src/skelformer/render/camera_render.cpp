// Projection of world meshes through the calibrated camera model, the studio floor and backdrop; see
// camera_render.h.
#include "skelformer/render/camera_render.h"

#include <torch/torch.h>

#include <Eigen/Geometry>

#include <cmath>
#include <limits>
#include <vector>

#include "skelformer/core/check.h"
#include "skelformer/core/tensor_npy.h"

namespace skelformer {

ProjectedMeshView project_world_mesh(const Camera& cam, const at::Tensor& vertices, const at::Tensor& faces,
                                     const at::Tensor& colors) {
  check_shape(vertices, {"V", 3}, "vertices", "project_world_mesh", /*finite=*/true);
  const at::Tensor w = vertices.detach().to(torch::kCPU, torch::kDouble).contiguous();
  const int64_t V = w.size(0);
  // Camera-frame points for every vertex at once: X_cam = X R^T + t.
  const Eigen::Matrix3d& R = cam.R;
  auto Rt = torch::tensor({R(0, 0), R(1, 0), R(2, 0), R(0, 1), R(1, 1), R(2, 1), R(0, 2), R(1, 2), R(2, 2)},
                          torch::kDouble).view({3, 3});
  auto t = torch::tensor({cam.t.x(), cam.t.y(), cam.t.z()}, torch::kDouble);
  at::Tensor camp = torch::matmul(w, Rt) + t;
  std::vector<double> px(static_cast<size_t>(2 * V));
  project_points(cam, w.data_ptr<double>(), V, px.data(), true);
  at::Tensor proj = torch::empty({V, 3}, torch::kDouble);
  proj.slice(1, 0, 2).copy_(torch::from_blob(px.data(), {V, 2}, torch::kDouble));
  proj.select(1, 2).copy_(camp.select(1, 2));
  ProjectedMeshView m;
  m.projected = proj;
  m.camera_points = camp;
  m.faces = faces;
  m.colors = colors;
  return m;
}

MeshView floor_mesh(const FloorOptions& o) {
  SF_THROW_IF(!(o.radius > 0 && o.tile > 0 && o.tile <= o.radius), "floor_mesh: radius {} and tile {} (expected 0 < tile <= radius)",
              o.radius, o.tile);
  Eigen::Vector3d up(o.up[0], o.up[1], o.up[2]);
  SF_THROW_IF(!(up.norm() > 0), "floor_mesh: the up vector is zero");
  up.normalize();
  // Two floor axes perpendicular to up.
  Eigen::Vector3d a = std::abs(up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  Eigen::Vector3d u = (a - a.dot(up) * up).normalized(), v = up.cross(u);
  const Eigen::Vector3d c(o.center[0], o.center[1], o.center[2]);
  const int n = static_cast<int>(std::ceil(o.radius / o.tile));
  constexpr int kSub = 4;
  std::vector<float> verts, cols;
  std::vector<int64_t> faces;
  for (int i = -n; i < n; ++i) {
    for (int j = -n; j < n; ++j) {
      const double ci = (i + 0.5) * o.tile, cj = (j + 0.5) * o.tile;
      if (std::hypot(ci, cj) > o.radius) continue;
      const auto& col = ((i + j) % 2 == 0) ? o.color_a : o.color_b;
      const int64_t base = static_cast<int64_t>(verts.size() / 3);
      for (int a1 = 0; a1 <= kSub; ++a1) {
        for (int b1 = 0; b1 <= kSub; ++b1) {
          const Eigen::Vector3d p = c + (i + a1 / double(kSub)) * o.tile * u + (j + b1 / double(kSub)) * o.tile * v;
          for (int k = 0; k < 3; ++k) verts.push_back(static_cast<float>(p[k])), cols.push_back(static_cast<float>(col[k]));
        }
      }
      for (int a1 = 0; a1 < kSub; ++a1) {
        for (int b1 = 0; b1 < kSub; ++b1) {
          const int64_t q = base + a1 * (kSub + 1) + b1;
          faces.insert(faces.end(), {q, q + kSub + 1, q + 1, q + 1, q + kSub + 1, q + kSub + 2});
        }
      }
    }
  }
  MeshView m;
  const int64_t V = static_cast<int64_t>(verts.size() / 3);
  m.vertices = torch::from_blob(verts.data(), {V, 3}, torch::kFloat).clone();
  m.colors = torch::from_blob(cols.data(), {V, 3}, torch::kFloat).clone();
  m.faces = torch::from_blob(faces.data(), {static_cast<int64_t>(faces.size() / 3), 3}, torch::kLong).clone();
  return m;
}

RenderResult render_camera_view(const std::vector<MeshView>& meshes, const Camera& cam, const CameraViewOptions& o) {
  SF_THROW_IF(cam.width <= 0 || cam.height <= 0,
              "render: camera '{}' has no image size ({}x{}); the calibration must give it", cam.name, cam.width,
              cam.height);
  Image backdrop(cam.width, cam.height);
  for (int y = 0; y < cam.height; ++y) {
    const double s = cam.height > 1 ? y / double(cam.height - 1) : 0.0;
    std::array<uint8_t, 3> c;
    for (int k = 0; k < 3; ++k)
      c[k] = static_cast<uint8_t>(std::lround(255.0 * ((1 - s) * o.backdrop_top[k] + s * o.backdrop_bottom[k])));
    uint8_t* row = backdrop.at(0, y);
    for (int x = 0; x < cam.width; ++x) row[3 * x] = c[0], row[3 * x + 1] = c[1], row[3 * x + 2] = c[2];
  }
  std::vector<ProjectedMeshView> views;
  views.reserve(meshes.size());
  for (const auto& m : meshes) views.push_back(project_world_mesh(cam, m.vertices, m.faces, m.colors));
  OverlayRenderOptions ro;
  ro.alpha = 1.0;
  ro.ambient = o.ambient;
  ro.light_dir = o.light_dir;
  ro.smooth = o.smooth;
  return render_projected_meshes(views, backdrop, ro);
}

}  // namespace skelformer
