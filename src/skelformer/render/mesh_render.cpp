// Z-buffered triangle rasteriser, look-at camera and panel composition; see mesh_render.h.
#include "skelformer/render/mesh_render.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "skelformer/core/check.h"
#include "skelformer/core/tensor_npy.h"

namespace skelformer {
namespace {

using Vec3 = std::array<double, 3>;

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 normalized(const Vec3& a) {
  double n = std::sqrt(dot(a, a));
  return n > 0 ? Vec3{a[0] / n, a[1] / n, a[2] / n} : Vec3{0, 0, 0};
}

// World -> camera rotation rows (x right, y down, z forward) for a look-at camera.
std::array<Vec3, 3> camera_rotation(const LookAtCamera& cam) {
  Vec3 z = normalized(sub(cam.target, cam.eye));
  SF_THROW_IF(dot(z, z) == 0, "render: camera eye and target coincide");
  Vec3 x = normalized(cross(z, cam.up));
  SF_THROW_IF(dot(x, x) == 0, "render: camera up vector is parallel to the viewing direction");
  Vec3 y = cross(z, x);
  return {x, y, z};
}

// CPU float64 [V, 3] and int64 [F, 3] copies of a mesh, checked.
struct MeshData {
  at::Tensor v, f, c, n;  // vertices, faces, colours (or undefined), vertex normals (world)
};

MeshData prepare(const MeshView& m, size_t index) {
  std::string ctx = "render: mesh " + std::to_string(index);
  check_shape(m.vertices, {"V", 3}, "vertices", ctx, /*finite=*/true);
  check_shape(m.faces, {"F", 3}, "faces", ctx);
  SF_THROW_IF(m.faces.is_floating_point(), "{}: faces must be integer indices", ctx);
  MeshData d;
  d.v = m.vertices.detach().to(torch::kCPU, torch::kDouble).contiguous();
  d.f = m.faces.detach().to(torch::kCPU, torch::kLong).contiguous();
  if (d.f.numel() > 0) {
    int64_t lo = d.f.min().item<int64_t>(), hi = d.f.max().item<int64_t>();
    SF_THROW_IF(lo < 0 || hi >= d.v.size(0), "{}: face indices span [{}, {}], expected [0, {}]", ctx, lo, hi,
                d.v.size(0) - 1);
  }
  if (m.colors.defined()) {
    check_shape(m.colors, {d.v.size(0), 3}, "colors", ctx + " (one RGB in [0,1] per vertex)");
    d.c = m.colors.detach().to(torch::kCPU, torch::kDouble).clamp(0, 1).contiguous();
  }
  // Area-weighted vertex normals.
  auto tri = d.v.index({d.f.reshape(-1)}).reshape({-1, 3, 3});
  auto fn = torch::cross(tri.select(1, 1) - tri.select(1, 0), tri.select(1, 2) - tri.select(1, 0), -1);
  d.n = torch::zeros_like(d.v).index_add_(0, d.f.select(1, 0), fn).index_add_(0, d.f.select(1, 1), fn)
            .index_add_(0, d.f.select(1, 2), fn);
  d.n = d.n / d.n.norm(2, -1, true).clamp_min(1e-20);
  return d;
}

double focal_pixels(const LookAtCamera& cam, int height) {
  SF_THROW_IF(!(cam.fov_y_deg > 0 && cam.fov_y_deg < 179), "render: fov_y_deg = {}, expected (0, 179)",
              cam.fov_y_deg);
  return 0.5 * height / std::tan(0.5 * cam.fov_y_deg * M_PI / 180.0);
}

// Rasterises one mesh into the image and z-buffer.
void rasterise(const MeshData& m, const LookAtCamera& cam, const RenderOptions& opt, RenderResult& out) {
  const auto Rw = camera_rotation(cam);
  const double f = focal_pixels(cam, opt.height);
  const double cx = 0.5 * opt.width, cy = 0.5 * opt.height;
  const Vec3 light = normalized(opt.light_dir);
  const int64_t V = m.v.size(0), F = m.f.size(0);
  const double* vp = m.v.data_ptr<double>();
  const double* np = m.n.data_ptr<double>();
  const double* cp = m.c.defined() ? m.c.data_ptr<double>() : nullptr;
  const int64_t* fp = m.f.data_ptr<int64_t>();
  // Camera-space positions, normals and screen coordinates.
  std::vector<Vec3> pc(V), nc(V);
  std::vector<double> sx(V), sy(V);
  for (int64_t i = 0; i < V; ++i) {
    Vec3 d = sub({vp[3 * i], vp[3 * i + 1], vp[3 * i + 2]}, cam.eye);
    Vec3 n{np[3 * i], np[3 * i + 1], np[3 * i + 2]};
    for (int r = 0; r < 3; ++r) {
      pc[i][r] = dot(Rw[r], d);
      nc[i][r] = dot(Rw[r], n);
    }
    double z = std::max(pc[i][2], 1e-12);
    sx[i] = f * pc[i][0] / z + cx;
    sy[i] = f * pc[i][1] / z + cy;
  }
  const int W = opt.width, H = opt.height;
  for (int64_t t = 0; t < F; ++t) {
    const int64_t a = fp[3 * t], b = fp[3 * t + 1], c = fp[3 * t + 2];
    if (pc[a][2] < cam.znear || pc[b][2] < cam.znear || pc[c][2] < cam.znear) continue;
    const double area = (sx[b] - sx[a]) * (sy[c] - sy[a]) - (sy[b] - sy[a]) * (sx[c] - sx[a]);
    if (std::abs(area) < 1e-12) continue;
    const int x0 = std::max(0, (int)std::floor(std::min({sx[a], sx[b], sx[c]})));
    const int x1 = std::min(W - 1, (int)std::ceil(std::max({sx[a], sx[b], sx[c]})));
    const int y0 = std::max(0, (int)std::floor(std::min({sy[a], sy[b], sy[c]})));
    const int y1 = std::min(H - 1, (int)std::ceil(std::max({sy[a], sy[b], sy[c]})));
    Vec3 flat = normalized(cross(sub(pc[b], pc[a]), sub(pc[c], pc[a])));
    for (int y = y0; y <= y1; ++y) {
      const double py = y + 0.5;
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5;
        // Screen-space barycentrics (normalised by the signed area, so either winding works).
        double w0 = ((sx[b] - px) * (sy[c] - py) - (sy[b] - py) * (sx[c] - px)) / area;
        double w1 = ((sx[c] - px) * (sy[a] - py) - (sy[c] - py) * (sx[a] - px)) / area;
        double w2 = 1.0 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        // Perspective-correct depth and attribute weights.
        const double iz = w0 / pc[a][2] + w1 / pc[b][2] + w2 / pc[c][2];
        const double z = 1.0 / iz;
        float& zb = out.depth[static_cast<size_t>(y) * W + x];
        if (z >= zb) continue;
        zb = static_cast<float>(z);
        const double b0 = w0 / pc[a][2] * z, b1 = w1 / pc[b][2] * z, b2 = w2 / pc[c][2] * z;
        Vec3 n = flat;
        if (opt.smooth) {
          n = normalized({b0 * nc[a][0] + b1 * nc[b][0] + b2 * nc[c][0], b0 * nc[a][1] + b1 * nc[b][1] + b2 * nc[c][1],
                          b0 * nc[a][2] + b1 * nc[b][2] + b2 * nc[c][2]});
        }
        const double shade = opt.ambient + (1.0 - opt.ambient) * std::abs(dot(n, light));
        uint8_t* px8 = out.image.at(x, y);
        for (int k = 0; k < 3; ++k) {
          double col = cp ? b0 * cp[3 * a + k] + b1 * cp[3 * b + k] + b2 * cp[3 * c + k] : opt.base_color[k];
          px8[k] = static_cast<uint8_t>(std::clamp(col * shade * 255.0 + 0.5, 0.0, 255.0));
        }
      }
    }
  }
}

struct Box {
  Vec3 lo, hi;
};

Box bounding_box(const at::Tensor& vertices) {
  check_shape(vertices, {"V", 3}, "vertices", "render: framing a camera", true);
  SF_THROW_IF(vertices.size(0) == 0, "render: cannot frame a camera on an empty mesh");
  auto v = vertices.detach().to(torch::kCPU, torch::kDouble);
  auto lo = std::get<0>(v.min(0)), hi = std::get<0>(v.max(0));
  Box b;
  for (int k = 0; k < 3; ++k) {
    b.lo[k] = lo[k].item<double>();
    b.hi[k] = hi[k].item<double>();
  }
  return b;
}

// Distance from the box centre along +z that fits the box in the view.
double fit_distance(const Box& b, double aspect, double fov_y_deg, double margin) {
  SF_THROW_IF(!(aspect > 0), "render: aspect {} must be > 0", aspect);
  double t = std::tan(0.5 * fov_y_deg * M_PI / 180.0);
  double ey = std::max(b.hi[1] - b.lo[1], 1e-3) * 0.5 * (1 + 2 * margin);
  double ex = std::max(b.hi[0] - b.lo[0], 1e-3) * 0.5 * (1 + 2 * margin);
  return std::max(ey / t, ex / (aspect * t)) + 0.5 * (b.hi[2] - b.lo[2]);
}

LookAtCamera camera_at(const Box& b, double distance, double fov_y_deg) {
  LookAtCamera cam;
  Vec3 c{0.5 * (b.lo[0] + b.hi[0]), 0.5 * (b.lo[1] + b.hi[1]), 0.5 * (b.lo[2] + b.hi[2])};
  cam.target = c;
  cam.eye = {c[0], c[1], c[2] + distance};
  cam.up = {0, 1, 0};
  cam.fov_y_deg = fov_y_deg;
  return cam;
}

}  // namespace

Image::Image(int w, int h, std::array<uint8_t, 3> fill) : width(w), height(h) {
  SF_THROW_IF(w <= 0 || h <= 0, "Image: size {}x{} must be positive", w, h);
  rgb.resize(static_cast<size_t>(w) * h * 3);
  for (size_t i = 0; i < rgb.size(); i += 3) std::copy(fill.begin(), fill.end(), rgb.begin() + i);
}

RenderResult render_meshes(const std::vector<MeshView>& meshes, const LookAtCamera& cam,
                           const RenderOptions& opt) {
  SF_THROW_IF(opt.width <= 0 || opt.height <= 0 || opt.width > 16384 || opt.height > 16384,
              "render: image size {}x{} must be in 1..16384", opt.width, opt.height);
  RenderResult out;
  out.image = Image(opt.width, opt.height, opt.background);
  out.depth.assign(static_cast<size_t>(opt.width) * opt.height, std::numeric_limits<float>::infinity());
  for (size_t i = 0; i < meshes.size(); ++i) rasterise(prepare(meshes[i], i), cam, opt, out);
  return out;
}

namespace {

// Area-weighted vertex normals of float64 [V, 3] points and int64 [F, 3] faces.
at::Tensor vertex_normals(const at::Tensor& v, const at::Tensor& f) {
  auto tri = v.index({f.reshape(-1)}).reshape({-1, 3, 3});
  auto fn = torch::cross(tri.select(1, 1) - tri.select(1, 0), tri.select(1, 2) - tri.select(1, 0), -1);
  auto n = torch::zeros_like(v).index_add_(0, f.select(1, 0), fn).index_add_(0, f.select(1, 1), fn)
               .index_add_(0, f.select(1, 2), fn);
  return n / n.norm(2, -1, true).clamp_min(1e-20);
}

}  // namespace

RenderResult render_projected_meshes(const std::vector<ProjectedMeshView>& meshes, const Image& background,
                                     const OverlayRenderOptions& opt) {
  SF_THROW_IF(background.width <= 0 || background.height <= 0 ||
                  background.rgb.size() != static_cast<size_t>(background.width) * background.height * 3,
              "render_projected_meshes: the background image is empty or inconsistent ({}x{}, {} bytes)",
              background.width, background.height, background.rgb.size());
  SF_THROW_IF(!(opt.alpha >= 0 && opt.alpha <= 1), "render_projected_meshes: alpha {} must be in [0, 1]", opt.alpha);
  SF_THROW_IF(!(opt.znear > 0), "render_projected_meshes: znear {} must be > 0", opt.znear);
  const int W = background.width, H = background.height;
  RenderResult out;
  out.image = background;
  out.depth.assign(static_cast<size_t>(W) * H, std::numeric_limits<float>::infinity());
  std::vector<std::array<uint8_t, 3>> color(static_cast<size_t>(W) * H);
  const Vec3 light = normalized(opt.light_dir);
  for (size_t mi = 0; mi < meshes.size(); ++mi) {
    const auto& m = meshes[mi];
    const std::string ctx = "render_projected_meshes: mesh " + std::to_string(mi);
    check_shape(m.projected, {"V", 3}, "projected", ctx);
    check_shape(m.faces, {"F", 3}, "faces", ctx);
    SF_THROW_IF(m.faces.is_floating_point(), "{}: faces must be integer indices", ctx);
    const at::Tensor pr = m.projected.detach().to(torch::kCPU, torch::kDouble).contiguous();
    const at::Tensor fa = m.faces.detach().to(torch::kCPU, torch::kLong).contiguous();
    const int64_t V = pr.size(0), F = fa.size(0);
    if (F > 0) {
      const int64_t lo = fa.min().item<int64_t>(), hi = fa.max().item<int64_t>();
      SF_THROW_IF(lo < 0 || hi >= V, "{}: face indices span [{}, {}], expected [0, {}]", ctx, lo, hi, V - 1);
    }
    at::Tensor nrm, col;
    if (m.camera_points.defined()) {
      check_shape(m.camera_points, {V, 3}, "camera_points", ctx + " (one camera-frame point per vertex)");
      nrm = vertex_normals(m.camera_points.detach().to(torch::kCPU, torch::kDouble).contiguous(), fa);
    }
    if (m.colors.defined()) {
      check_shape(m.colors, {V, 3}, "colors", ctx + " (one RGB in [0,1] per vertex)");
      col = m.colors.detach().to(torch::kCPU, torch::kDouble).clamp(0, 1).contiguous();
    }
    const double* p = pr.data_ptr<double>();
    const int64_t* fp = fa.data_ptr<int64_t>();
    const double* np = nrm.defined() ? nrm.data_ptr<double>() : nullptr;
    const double* cp = col.defined() ? col.data_ptr<double>() : nullptr;
    auto u = [&](int64_t i) { return p[3 * i]; };
    auto v = [&](int64_t i) { return p[3 * i + 1]; };
    auto z = [&](int64_t i) { return p[3 * i + 2]; };
    for (int64_t t = 0; t < F; ++t) {
      const int64_t a = fp[3 * t], b = fp[3 * t + 1], c = fp[3 * t + 2];
      bool ok = true;
      for (int64_t i : {a, b, c})
        ok = ok && std::isfinite(u(i)) && std::isfinite(v(i)) && std::isfinite(z(i)) && z(i) >= opt.znear;
      if (!ok) continue;
      const double area = (u(b) - u(a)) * (v(c) - v(a)) - (v(b) - v(a)) * (u(c) - u(a));
      if (std::abs(area) < 1e-12) continue;
      const double umin = std::min({u(a), u(b), u(c)}), umax = std::max({u(a), u(b), u(c)});
      const double vmin = std::min({v(a), v(b), v(c)}), vmax = std::max({v(a), v(b), v(c)});
      if (umax < 0 || vmax < 0 || umin > W || vmin > H) continue;
      const int x0 = std::max(0, static_cast<int>(std::floor(umin)));
      const int x1 = std::min(W - 1, static_cast<int>(std::ceil(umax)));
      const int y0 = std::max(0, static_cast<int>(std::floor(vmin)));
      const int y1 = std::min(H - 1, static_cast<int>(std::ceil(vmax)));
      Vec3 flat{0, 0, -1};
      if (np) {
        Vec3 na{np[3 * a], np[3 * a + 1], np[3 * a + 2]}, nb{np[3 * b], np[3 * b + 1], np[3 * b + 2]},
            nc{np[3 * c], np[3 * c + 1], np[3 * c + 2]};
        flat = normalized({na[0] + nb[0] + nc[0], na[1] + nb[1] + nc[1], na[2] + nb[2] + nc[2]});
      }
      for (int y = y0; y <= y1; ++y) {
        const double py = y + 0.5;
        for (int x = x0; x <= x1; ++x) {
          const double px = x + 0.5;
          const double w0 = ((u(b) - px) * (v(c) - py) - (v(b) - py) * (u(c) - px)) / area;
          const double w1 = ((u(c) - px) * (v(a) - py) - (v(c) - py) * (u(a) - px)) / area;
          const double w2 = 1.0 - w0 - w1;
          if (w0 < 0 || w1 < 0 || w2 < 0) continue;
          const double zz = 1.0 / (w0 / z(a) + w1 / z(b) + w2 / z(c));
          const size_t pix = static_cast<size_t>(y) * W + x;
          if (zz >= out.depth[pix]) continue;
          out.depth[pix] = static_cast<float>(zz);
          const double b0 = w0 / z(a) * zz, b1 = w1 / z(b) * zz, b2 = w2 / z(c) * zz;
          double shade = 1.0;
          if (np) {
            Vec3 n = flat;
            if (opt.smooth)
              n = normalized({b0 * np[3 * a] + b1 * np[3 * b] + b2 * np[3 * c],
                              b0 * np[3 * a + 1] + b1 * np[3 * b + 1] + b2 * np[3 * c + 1],
                              b0 * np[3 * a + 2] + b1 * np[3 * b + 2] + b2 * np[3 * c + 2]});
            shade = opt.ambient + (1.0 - opt.ambient) * std::abs(dot(n, light));
          }
          for (int k = 0; k < 3; ++k) {
            const double cc = cp ? b0 * cp[3 * a + k] + b1 * cp[3 * b + k] + b2 * cp[3 * c + k] : opt.base_color[k];
            color[pix][k] = static_cast<uint8_t>(std::clamp(cc * shade * 255.0 + 0.5, 0.0, 255.0));
          }
        }
      }
    }
  }
  for (size_t pix = 0; pix < out.depth.size(); ++pix) {
    if (!std::isfinite(out.depth[pix])) continue;
    uint8_t* q = out.image.rgb.data() + 3 * pix;
    for (int k = 0; k < 3; ++k)
      q[k] = static_cast<uint8_t>(std::clamp(opt.alpha * color[pix][k] + (1.0 - opt.alpha) * q[k] + 0.5, 0.0, 255.0));
  }
  return out;
}

LookAtCamera front_camera(const at::Tensor& vertices, double aspect, double fov_y_deg, double margin) {
  Box b = bounding_box(vertices);
  return camera_at(b, fit_distance(b, aspect, fov_y_deg, margin), fov_y_deg);
}

Image render_panels(const std::vector<MeshView>& meshes, const RenderOptions& opt) {
  SF_THROW_IF(meshes.empty(), "render_panels: no meshes given");
  const double fov = 35.0, aspect = double(opt.width) / opt.height;
  std::vector<Box> boxes;
  double dist = 0;
  for (const auto& m : meshes) {
    boxes.push_back(bounding_box(m.vertices));
    dist = std::max(dist, fit_distance(boxes.back(), aspect, fov, 0.08));
  }
  std::vector<Image> panels;
  for (size_t i = 0; i < meshes.size(); ++i) {
    panels.push_back(render_meshes({meshes[i]}, camera_at(boxes[i], dist, fov), opt).image);
  }
  return hstack(panels);
}

}  // namespace skelformer
