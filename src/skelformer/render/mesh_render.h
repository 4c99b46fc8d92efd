// A small CPU software renderer for previews and documentation images: z-buffered triangle rasterisation with a
// look-at pinhole camera, Lambert + ambient shading and optional per-vertex colours; panels side by side; 2D
// keypoint / skeleton overlays; PNG output (zlib, no OpenCV needed).
//
// Frames and units: vertices in metres in the world frame. The camera follows the project's OpenCV convention:
// x_cam = R (X - eye), camera x right, y down, z forward (viewing direction); pixel (u, v) = f (x/z, y/z) +
// (W/2, H/2), origin at the top-left pixel's corner, pixel centres at +0.5. Depth values are camera z (metres).
#pragma once

#include <ATen/Tensor.h>

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace skelformer {

/// 8-bit RGB image, row-major, 3 bytes per pixel.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgb;  // [height * width * 3]

  Image() = default;
  Image(int w, int h, std::array<uint8_t, 3> fill = {255, 255, 255});
  uint8_t* at(int x, int y) { return rgb.data() + (static_cast<size_t>(y) * width + x) * 3; }
  const uint8_t* at(int x, int y) const { return rgb.data() + (static_cast<size_t>(y) * width + x) * 3; }
};

/// Look-at pinhole camera (world frame, metres). fov_y_deg: vertical field of view.
struct LookAtCamera {
  std::array<double, 3> eye{0, 1, 4};
  std::array<double, 3> target{0, 1, 0};
  std::array<double, 3> up{0, 1, 0};  // world up (SMPL: +y)
  double fov_y_deg = 35.0;
  double znear = 0.01;  // triangles with a vertex closer than this are skipped
};

/// One mesh: vertices [V, 3] float (metres, world), faces [F, 3] int64 (indices into V), colors [V, 3] float
/// in [0, 1] or undefined (then RenderOptions::base_color).
struct MeshView {
  at::Tensor vertices;
  at::Tensor faces;
  at::Tensor colors;
};

struct RenderOptions {
  int width = 480;
  int height = 640;
  std::array<uint8_t, 3> background{255, 255, 255};
  std::array<double, 3> base_color{0.72, 0.74, 0.80};  // RGB in [0, 1]
  double ambient = 0.25;                              // shade = ambient + (1 - ambient) * |n . l|
  std::array<double, 3> light_dir{-0.3, -0.5, -1.0};  // towards the light, camera frame (-z = to the camera)
  bool smooth = true;                                 // interpolate vertex normals (else flat per face)
};

/// A rendered image and its z-buffer (camera z in metres; +inf where nothing was drawn), [height * width].
struct RenderResult {
  Image image;
  std::vector<float> depth;
};

/// Rasterises the meshes (all in one z-buffer) seen from `cam`. Throws Error for bad shapes or indices.
RenderResult render_meshes(const std::vector<MeshView>& meshes, const LookAtCamera& cam, const RenderOptions& opt);

/// A mesh the caller has already projected (any camera model, distortion included): per vertex the pixel (u, v)
/// in the convention above (pixel (i, j) covers [i, i+1) x [j, j+1)) and the camera-frame depth z (metres, > 0 in
/// front of the camera), `projected` [V, 3] = (u, v, z). `camera_points` [V, 3]: the vertices in the camera frame
/// (x right, y down, z forward; metres), used only for the Lambert shading normals; undefined gives an unshaded
/// (ambient + full light) colour. faces [F, 3] int64; colors [V, 3] in [0, 1] or undefined (base_color).
struct ProjectedMeshView {
  at::Tensor projected;
  at::Tensor faces;
  at::Tensor camera_points;
  at::Tensor colors;
};

struct OverlayRenderOptions {
  std::array<double, 3> base_color{0.55, 0.75, 1.0};  // RGB in [0, 1]
  double alpha = 0.5;                                 // 1 = opaque mesh, 0 = background only
  double ambient = 0.25;                              // shade = ambient + (1 - ambient) * |n . l|
  std::array<double, 3> light_dir{0.0, 0.0, -1.0};    // towards the light, camera frame (-z = to the camera)
  bool smooth = true;                                 // interpolate vertex normals (else flat per face)
  double znear = 0.01;                                // triangles with a vertex nearer than this (or NaN) are skipped
};

/// Rasterises the projected meshes into one z-buffer (perspective-correct: screen-space barycentrics weighted
/// by 1/z) and blends the nearest surface over `background`: out = alpha * shaded + (1 - alpha) * background at
/// covered pixels, the background elsewhere; only the nearest surface of a pixel is blended, so hidden parts of
/// the mesh do not show through. The result has the background's size; depth is camera z (+inf where nothing
/// was drawn). Throws Error for bad shapes, indices or options.
RenderResult render_projected_meshes(const std::vector<ProjectedMeshView>& meshes, const Image& background,
                                     const OverlayRenderOptions& opt = {});

/// A front camera (looking along -z from +z, y up) framing the axis-aligned box [lo, hi] of vertices [V, 3]
/// with `margin` (fraction of the size) around it, for an image of aspect width/height.
LookAtCamera front_camera(const at::Tensor& vertices, double aspect, double fov_y_deg = 35.0,
                          double margin = 0.08);

/// Renders each mesh in its own panel (opt.width x opt.height each), side by side, left to right. Every panel
/// uses the same camera distance (from the largest mesh) and is centred on its own mesh, so sizes compare.
Image render_panels(const std::vector<MeshView>& meshes, const RenderOptions& opt);

/// Images of equal height -> one image, left to right. Throws Error when the heights differ.
Image hstack(const std::vector<Image>& images);

/// Draws 2D keypoints and skeleton edges on `img`: points [K, 2] pixels (x right, y down), confidence [K] or
/// undefined (all 1); points with confidence <= min_confidence (and their edges) are skipped.
void draw_keypoints(Image& img, const at::Tensor& points, const at::Tensor& confidence,
                    const std::vector<std::pair<int, int>>& edges, std::array<uint8_t, 3> color = {230, 40, 40},
                    int radius = 3, double min_confidence = 0.0);

/// Encodes an RGB PNG (8-bit, zlib-deflated) into bytes.
std::string encode_png(const Image& img);
/// Writes `img` to `path` as PNG, atomically.
void write_png(const Image& img, const std::string& path);

}  // namespace skelformer
