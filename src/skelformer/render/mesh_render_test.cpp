// Rasteriser on synthetic cubes: pixel coverage against the pinhole projection, depth values and occlusion
// order, shading, camera axes, panels, overlays and PNG encoding (decoded independently).
#include "skelformer/render/mesh_render.h"

#include <gtest/gtest.h>
#include <torch/torch.h>
#include <zlib.h>

#include <cmath>

#include "skelformer/core/check.h"

#ifdef SKELFORMER_TEST_WITH_OPENCV
#include <opencv2/imgcodecs.hpp>
#endif

namespace skelformer {
namespace {

// Axis-aligned cube of side `size` centred at c, outward-wound triangles.
MeshView cube(double size, std::array<double, 3> c) {
  std::vector<double> v;
  for (int i = 0; i < 8; ++i) {
    v.push_back(c[0] + size * ((i & 1) ? 0.5 : -0.5));
    v.push_back(c[1] + size * ((i & 2) ? 0.5 : -0.5));
    v.push_back(c[2] + size * ((i & 4) ? 0.5 : -0.5));
  }
  std::vector<int64_t> f = {0, 2, 1, 1, 2, 3,  4, 5, 6, 5, 7, 6,  0, 1, 4, 1, 5, 4,
                            2, 6, 3, 3, 6, 7,  0, 4, 2, 2, 4, 6,  1, 3, 5, 3, 7, 5};
  MeshView m;
  m.vertices = torch::tensor(v, torch::kDouble).reshape({8, 3}).to(torch::kFloat);
  m.faces = torch::tensor(f, torch::kLong).reshape({12, 3});
  return m;
}

LookAtCamera front(double z = 5.0, double fov = 40.0) {
  LookAtCamera cam;
  cam.eye = {0, 0, z};
  cam.target = {0, 0, 0};
  cam.fov_y_deg = fov;
  return cam;
}

RenderOptions square(int n) {
  RenderOptions o;
  o.width = n;
  o.height = n;
  o.background = {255, 255, 255};
  return o;
}

bool is_background(const Image& im, int x, int y) {
  const uint8_t* p = im.at(x, y);
  return p[0] == 255 && p[1] == 255 && p[2] == 255;
}

TEST(MeshRender, CubeCoverageMatchesProjectedSquare) {
  auto opt = square(200);
  auto r = render_meshes({cube(1.0, {0, 0, 0})}, front(), opt);
  const double f = 100.0 / std::tan(20.0 * M_PI / 180.0);
  const double side = 2 * f * 0.5 / 4.5;  // the front face at distance 4.5 hides the rest
  int count = 0, xmin = 1000, xmax = -1;
  for (int y = 0; y < 200; ++y)
    for (int x = 0; x < 200; ++x)
      if (std::isfinite(r.depth[y * 200 + x])) {
        ++count;
        xmin = std::min(xmin, x);
        xmax = std::max(xmax, x);
        EXPECT_FALSE(is_background(r.image, x, y));
      }
  EXPECT_NEAR(count, side * side, 2 * side);
  EXPECT_NEAR(xmax - xmin + 1, side, 1.5);
  EXPECT_NEAR(0.5 * (xmin + xmax + 1), 100.0, 1.0);
  EXPECT_NEAR(r.depth[100 * 200 + 100], 4.5, 1e-5);
  EXPECT_TRUE(is_background(r.image, 5, 5));
}

TEST(MeshRender, NearerMeshWinsWhateverTheDrawOrder) {
  auto opt = square(200);
  auto red = cube(1.0, {0, 0, 1.0});
  red.colors = torch::tensor({1.0f, 0.0f, 0.0f}).expand({8, 3});
  auto blue = cube(2.0, {0, 0, -1.0});
  blue.colors = torch::tensor({0.0f, 0.0f, 1.0f}).expand({8, 3});
  for (bool red_first : {true, false}) {
    auto r = render_meshes(red_first ? std::vector<MeshView>{red, blue} : std::vector<MeshView>{blue, red},
                           front(), opt);
    const uint8_t* c = r.image.at(100, 100);
    EXPECT_GT(c[0], 40);
    EXPECT_EQ(c[2], 0);
    EXPECT_NEAR(r.depth[100 * 200 + 100], 3.5, 1e-5);
    // Outside the red square (half-size 0.5/3.5*f = 39 px) but inside the blue one (1/5*f = 55 px).
    const uint8_t* b = r.image.at(100 + 47, 100);
    EXPECT_EQ(b[0], 0);
    EXPECT_GT(b[2], 40);
    EXPECT_NEAR(r.depth[100 * 200 + 147], 5.0, 1e-5);
  }
}

TEST(MeshRender, LambertShadingOfAFaceFacingTheLight) {
  auto opt = square(100);
  opt.smooth = false;
  opt.light_dir = {0, 0, -1};  // from the camera
  opt.ambient = 0.2;
  auto r = render_meshes({cube(1.0, {0, 0, 0})}, front(), opt);
  const uint8_t* c = r.image.at(50, 50);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(c[k], opt.base_color[k] * 255, 1.0);
  // A light at 60 degrees from the normal: ambient + (1 - ambient) cos 60.
  opt.light_dir = {std::sin(M_PI / 3), 0, -std::cos(M_PI / 3)};
  auto r2 = render_meshes({cube(1.0, {0, 0, 0})}, front(), opt);
  EXPECT_NEAR(r2.image.at(50, 50)[0], opt.base_color[0] * 255 * (0.2 + 0.8 * 0.5), 1.0);
}

TEST(MeshRender, CameraAxesFollowTheConvention) {
  // A small cube at world +x, +y seen from +z: right half and upper half of the image.
  auto opt = square(100);
  auto r = render_meshes({cube(0.2, {1.0, 1.0, 0})}, front(), opt);
  double sx = 0, sy = 0;
  int n = 0;
  for (int y = 0; y < 100; ++y)
    for (int x = 0; x < 100; ++x)
      if (std::isfinite(r.depth[y * 100 + x])) sx += x + 0.5, sy += y + 0.5, ++n;
  ASSERT_GT(n, 0);
  const double f = 50.0 / std::tan(20.0 * M_PI / 180.0);
  EXPECT_NEAR(sx / n, 50 + f * 1.0 / 4.9, 1.5);
  EXPECT_NEAR(sy / n, 50 - f * 1.0 / 4.9, 1.5);
}

TEST(MeshRender, BehindCameraAndBadInput) {
  auto opt = square(50);
  auto r = render_meshes({cube(1.0, {0, 0, 8})}, front(), opt);  // behind the eye at z = 5
  for (float d : r.depth) ASSERT_TRUE(std::isinf(d));
  auto bad = cube(1.0, {0, 0, 0});
  bad.faces = bad.faces.clone();
  bad.faces[0][0] = 8;
  EXPECT_THROW(render_meshes({bad}, front(), opt), Error);
  auto bad2 = cube(1.0, {0, 0, 0});
  bad2.colors = torch::ones({7, 3});
  EXPECT_THROW(render_meshes({bad2}, front(), opt), Error);
  LookAtCamera degenerate = front();
  degenerate.up = {0, 0, 1};  // parallel to the viewing direction
  EXPECT_THROW(render_meshes({cube(1.0, {0, 0, 0})}, degenerate, opt), Error);
}

TEST(MeshRender, FrontCameraAndPanelsFrameTheMeshes) {
  RenderOptions opt;
  opt.width = 120;
  opt.height = 160;
  auto tall = cube(1.0, {0, 0, 0});
  tall.vertices = tall.vertices * torch::tensor({0.4f, 1.8f, 0.3f}) + torch::tensor({2.0f, 0.9f, -1.0f});
  auto cam = front_camera(tall.vertices, 120.0 / 160.0);
  auto r = render_meshes({tall}, cam, opt);
  int top = 1000, bottom = -1;
  for (int y = 0; y < 160; ++y)
    for (int x = 0; x < 120; ++x)
      if (std::isfinite(r.depth[y * 120 + x])) top = std::min(top, y), bottom = std::max(bottom, y);
  EXPECT_GT(top, 0);  // inside the frame, with a margin
  EXPECT_LT(bottom, 159);
  EXPECT_GT(bottom - top, 0.7 * 160);  // and filling it
  auto panels = render_panels({tall, cube(0.5, {0, 0, 0})}, opt);
  EXPECT_EQ(panels.width, 240);
  EXPECT_EQ(panels.height, 160);
  EXPECT_THROW(hstack({Image(10, 10), Image(10, 11)}), Error);
}

// A square [x0, x1) x [y0, y1) pixels at camera depth z as two triangles (u, v, z), and its camera-frame points
// (a plane facing the camera, so Lambert with the light at the camera gives full light).
ProjectedMeshView projected_quad(double x0, double y0, double x1, double y1, double z) {
  const double f = 100.0;  // for the camera points: any focal length gives the same plane orientation
  std::vector<double> p = {x0, y0, z, x1, y0, z, x1, y1, z, x0, y1, z};
  std::vector<double> c;
  for (int i = 0; i < 4; ++i) {
    c.push_back((p[3 * i] - 100) / f * z);
    c.push_back((p[3 * i + 1] - 100) / f * z);
    c.push_back(z);
  }
  ProjectedMeshView m;
  m.projected = torch::tensor(p, torch::kDouble).reshape({4, 3});
  m.camera_points = torch::tensor(c, torch::kDouble).reshape({4, 3});
  m.faces = torch::tensor(std::vector<int64_t>{0, 1, 2, 0, 2, 3}, torch::kLong).reshape({2, 3});
  return m;
}

TEST(ProjectedRender, QuadCoversItsPixelsAndBlendsWithAlpha) {
  Image bg(40, 30, {0, 0, 200});
  OverlayRenderOptions o;
  o.base_color = {1.0, 1.0, 1.0};
  o.alpha = 0.5;
  o.ambient = 0.25;
  const auto r = render_projected_meshes({projected_quad(10, 5, 20, 15, 2.0)}, bg, o);
  ASSERT_EQ(r.image.width, 40);
  ASSERT_EQ(r.image.height, 30);
  int covered = 0;
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x) {
      const bool inside = x >= 10 && x < 20 && y >= 5 && y < 15;  // pixel centres inside the square
      EXPECT_EQ(std::isfinite(r.depth[y * 40 + x]), inside) << x << "," << y;
      const uint8_t* p = r.image.at(x, y);
      if (inside) {
        ++covered;
        EXPECT_NEAR(r.depth[y * 40 + x], 2.0, 1e-6);
        // Facing the light: shade 1, white over (0, 0, 200) at alpha 0.5.
        EXPECT_NEAR(p[0], 128, 1);
        EXPECT_NEAR(p[1], 128, 1);
        EXPECT_NEAR(p[2], 228, 1);
      } else {
        EXPECT_EQ(p[0], 0);
        EXPECT_EQ(p[1], 0);
        EXPECT_EQ(p[2], 200);
      }
    }
  EXPECT_EQ(covered, 100);
  // The background is not modified in place.
  EXPECT_EQ(bg.at(15, 10)[0], 0);
}

TEST(ProjectedRender, NearestSurfaceWinsAndOnlyItIsBlended) {
  Image bg(40, 30, {0, 0, 0});
  OverlayRenderOptions o;
  o.alpha = 1.0;
  ProjectedMeshView red = projected_quad(5, 5, 25, 25, 3.0), green = projected_quad(15, 10, 35, 20, 1.5);
  red.colors = torch::tensor({1.0, 0.0, 0.0}, torch::kDouble).repeat({4, 1});
  green.colors = torch::tensor({0.0, 1.0, 0.0}, torch::kDouble).repeat({4, 1});
  for (const auto& order : {std::vector<ProjectedMeshView>{red, green}, std::vector<ProjectedMeshView>{green, red}}) {
    const auto r = render_projected_meshes(order, bg, o);
    EXPECT_EQ(r.image.at(20, 15)[1], 255);  // the overlap: green is nearer
    EXPECT_EQ(r.image.at(20, 15)[0], 0);
    EXPECT_NEAR(r.depth[15 * 40 + 20], 1.5, 1e-6);
    EXPECT_EQ(r.image.at(8, 8)[0], 255);  // red alone
    EXPECT_EQ(r.image.at(30, 12)[1], 255);  // green alone
  }
  // Semi-transparent: the hidden red surface does not show through the green one.
  o.alpha = 0.5;
  const auto r = render_projected_meshes({red, green}, bg, o);
  EXPECT_EQ(r.image.at(20, 15)[0], 0);
  EXPECT_NEAR(r.image.at(20, 15)[1], 128, 1);
}

TEST(ProjectedRender, SkipsTrianglesBehindTheCameraAndRejectsBadInput) {
  Image bg(20, 20, {10, 20, 30});
  auto behind = projected_quad(2, 2, 18, 18, -1.0);
  auto r = render_projected_meshes({behind}, bg, {});
  for (float d : r.depth) EXPECT_FALSE(std::isfinite(d));
  EXPECT_EQ(r.image.rgb, bg.rgb);
  auto nan = projected_quad(2, 2, 18, 18, 1.0);
  nan.projected[1][0] = NAN;  // a vertex that did not project: its triangle is skipped, the other one drawn
  r = render_projected_meshes({nan}, bg, {});
  EXPECT_FALSE(std::isfinite(r.depth[3 * 20 + 15]));  // upper-right half: triangle (0, 1, 2) holds the NaN
  EXPECT_TRUE(std::isfinite(r.depth[15 * 20 + 3]));    // lower-left half: triangle (0, 2, 3)
  auto bad = projected_quad(2, 2, 18, 18, 1.0);
  bad.faces = torch::tensor(std::vector<int64_t>{0, 1, 4}, torch::kLong).reshape({1, 3});
  EXPECT_THROW(render_projected_meshes({bad}, bg, {}), Error);
  OverlayRenderOptions o;
  o.alpha = 1.5;
  EXPECT_THROW(render_projected_meshes({projected_quad(2, 2, 18, 18, 1.0)}, bg, o), Error);
}

TEST(Overlay, DrawsPointsAndEdgesAndSkipsUnseen) {
  Image img(64, 48);
  auto pts = torch::tensor({{10.0, 10.0}, {50.0, 10.0}, {30.0, 40.0}});
  auto conf = torch::tensor({1.0, 1.0, 0.0});
  draw_keypoints(img, pts, conf, {{0, 1}, {1, 2}}, {0, 200, 0}, 2);
  EXPECT_EQ(img.at(10, 10)[1], 200);
  EXPECT_EQ(img.at(30, 10)[1], 200);     // on the edge 0-1
  EXPECT_TRUE(is_background(img, 30, 40));  // confidence 0: not drawn, nor its edge
  EXPECT_TRUE(is_background(img, 40, 25));
  EXPECT_THROW(draw_keypoints(img, pts, conf, {{0, 3}}), Error);
}

// Minimal independent PNG reader for our own output: one IDAT, filter 0, RGB8.
Image decode_own_png(const std::string& png) {
  auto u32 = [&](size_t o) {
    return (uint32_t(uint8_t(png[o])) << 24) | (uint32_t(uint8_t(png[o + 1])) << 16) |
           (uint32_t(uint8_t(png[o + 2])) << 8) | uint32_t(uint8_t(png[o + 3]));
  };
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(png.substr(12, 4), "IHDR");
  int w = u32(16), h = u32(20);
  size_t o = 8 + 12 + 13;
  EXPECT_EQ(png.substr(o + 4, 4), "IDAT");
  uint32_t len = u32(o);
  uint32_t crc = crc32(0L, reinterpret_cast<const Bytef*>(png.data() + o + 4), len + 4);
  EXPECT_EQ(crc, u32(o + 8 + len));
  std::string raw(size_t(h) * (3 * w + 1), '\0');
  uLongf rl = raw.size();
  EXPECT_EQ(uncompress(reinterpret_cast<Bytef*>(raw.data()), &rl, reinterpret_cast<const Bytef*>(png.data() + o + 8), len),
            Z_OK);
  Image im(w, h);
  for (int y = 0; y < h; ++y) {
    EXPECT_EQ(raw[y * (3 * w + 1)], 0);
    std::copy(raw.begin() + y * (3 * w + 1) + 1, raw.begin() + (y + 1) * (3 * w + 1), im.at(0, y));
  }
  return im;
}

TEST(Png, EncodesPixelsExactly) {
  auto r = render_meshes({cube(1.0, {0, 0, 0})}, front(), square(37));
  auto png = encode_png(r.image);
  auto back = decode_own_png(png);
  EXPECT_EQ(back.rgb, r.image.rgb);
#ifdef SKELFORMER_TEST_WITH_OPENCV
  std::vector<uint8_t> bytes(png.begin(), png.end());
  cv::Mat m = cv::imdecode(bytes, cv::IMREAD_COLOR);  // BGR
  ASSERT_EQ(m.cols, 37);
  ASSERT_EQ(m.rows, 37);
  for (int y = 0; y < 37; ++y)
    for (int x = 0; x < 37; ++x)
      for (int k = 0; k < 3; ++k) ASSERT_EQ(m.at<cv::Vec3b>(y, x)[2 - k], r.image.at(x, y)[k]);
#endif
}

}  // namespace
}  // namespace skelformer
