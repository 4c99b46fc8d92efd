// Rendering through a calibrated camera (camera/camera.h: R, t, K and the lens distortion) at the camera's own
// resolution: world meshes are projected vertex by vertex with the full camera model, then rasterised by
// render_projected_meshes (mesh_render.h) over a backdrop. A studio scene adds a checkered floor and a vertical
// gradient behind it, so that a person detector sees a person standing in a room rather than a cut-out.
//
// Frames and units: vertices in metres in the world frame of the calibration; pixels in the project convention
// (pixel (i, j) covers [i, i+1) x [j, j+1)). Triangles with a vertex behind the camera are skipped, so a floor
// must not reach behind a camera (floor_mesh's radius).
#pragma once

#include <ATen/Tensor.h>

#include <array>

#include "skelformer/camera/camera.h"
#include "skelformer/render/mesh_render.h"

namespace skelformer {

/// World mesh (vertices [V, 3], faces [F, 3] int64, colours [V, 3] in [0, 1] or undefined) -> its projection
/// through `cam`: projected [V, 3] = (u, v, z) with the distortion applied, camera_points [V, 3]. Vertices
/// behind the camera get z <= 0 and NaN pixels (their triangles are not drawn). Throws Error for bad shapes.
ProjectedMeshView project_world_mesh(const Camera& cam, const at::Tensor& vertices, const at::Tensor& faces,
                                     const at::Tensor& colors = {});

struct FloorOptions {
  std::array<double, 3> center{0, 0, 0};  // a point of the floor (world, metres)
  std::array<double, 3> up{0, 0, 1};      // the floor's normal (world up), normalised internally
  double radius = 3.0;                    // tiles whose centre is farther than this from `center` are left out
  double tile = 0.5;                      // tile edge (metres); each tile is split into 4 x 4 quads so that
                                          // lens distortion bends its edges
  std::array<double, 3> color_a{0.55, 0.52, 0.48};  // the checker's two colours, RGB in [0, 1]
  std::array<double, 3> color_b{0.42, 0.40, 0.37};
};

/// A checkered floor disc as one mesh (vertices, faces, per-vertex colours; each tile has its own vertices).
MeshView floor_mesh(const FloorOptions& options);

struct CameraViewOptions {
  std::array<double, 3> backdrop_top{0.78, 0.80, 0.84};     // the gradient behind the scene, RGB in [0, 1]
  std::array<double, 3> backdrop_bottom{0.60, 0.62, 0.66};
  double ambient = 0.35;                                    // shade = ambient + (1 - ambient) * |n . l|
  std::array<double, 3> light_dir{-0.35, -0.8, -0.5};       // towards the light, camera frame (y down: -y = up)
  bool smooth = true;
};

/// Renders world meshes as `cam` sees them, at cam.width x cam.height (both must be > 0), opaque, over the
/// backdrop gradient. Throws Error naming the camera when its size is unknown.
RenderResult render_camera_view(const std::vector<MeshView>& meshes, const Camera& cam,
                                const CameraViewOptions& options = {});

}  // namespace skelformer
