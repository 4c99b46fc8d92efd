#include "skelformer/pipeline/capture_overlay.h"

#include <torch/torch.h>

#include <filesystem>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#if SF_PIPELINE_WITH_OPENCV
#include <opencv2/videoio.hpp>

#include "skelformer/io/video_io.h"
#endif
#include "skelformer/render/mesh_render.h"
#include "skelformer/triangulation/sequence.h"

namespace fs = std::filesystem;

namespace skelformer {
#if SF_PIPELINE_WITH_OPENCV
namespace {

Image image_from_bgr(const cv::Mat& bgr) {
  SF_CHECK(bgr.type() == CV_8UC3);
  Image im(bgr.cols, bgr.rows);
  for (int y = 0; y < bgr.rows; ++y) {
    const uint8_t* s = bgr.ptr<uint8_t>(y);
    uint8_t* d = im.at(0, y);
    for (int x = 0; x < bgr.cols; ++x, s += 3, d += 3) d[0] = s[2], d[1] = s[1], d[2] = s[0];
  }
  return im;
}

cv::Mat bgr_from_image(const Image& im) {
  cv::Mat m(im.height, im.width, CV_8UC3);
  for (int y = 0; y < im.height; ++y) {
    const uint8_t* s = im.at(0, y);
    uint8_t* d = m.ptr<uint8_t>(y);
    for (int x = 0; x < im.width; ++x, s += 3, d += 3) d[0] = s[2], d[1] = s[1], d[2] = s[0];
  }
  return m;
}

// World vertices [V, 3] float64 -> the mesh as camera `cam` sees it: (u, v, z) and camera-frame points.
ProjectedMeshView project_mesh(const Camera& cam, const at::Tensor& world, const at::Tensor& faces) {
  const int64_t V = world.size(0);
  const double* w = world.data_ptr<double>();
  std::vector<double> px(static_cast<size_t>(2 * V));
  project_points(cam, w, V, px.data(), true);
  at::Tensor proj = torch::empty({V, 3}, torch::kDouble), camp = torch::empty({V, 3}, torch::kDouble);
  double* p = proj.data_ptr<double>();
  double* c = camp.data_ptr<double>();
  for (int64_t i = 0; i < V; ++i) {
    const Eigen::Vector3d x = cam.R * Eigen::Vector3d(w[3 * i], w[3 * i + 1], w[3 * i + 2]) + cam.t;
    p[3 * i] = px[2 * i];
    p[3 * i + 1] = px[2 * i + 1];
    p[3 * i + 2] = x.z();
    for (int k = 0; k < 3; ++k) c[3 * i + k] = x[k];
  }
  ProjectedMeshView m;
  m.projected = proj;
  m.camera_points = camp;
  m.faces = faces;
  return m;
}

}  // namespace

std::vector<std::string> write_capture_overlays(const std::vector<Camera>& cameras,
                                                const std::vector<std::string>& videos, const MotionSequence& motion,
                                                const BodyModel& body, const std::string& dir,
                                                const CaptureOverlayOptions& opt) {
  SF_THROW_IF(opt.every <= 0, "capture --overlay: {} (expected a frame step > 0)", opt.every);
  SF_THROW_IF(videos.empty(), "capture --overlay draws the body on the videos: it needs --videos");
  const int64_t F = motion.num_frames();
  std::vector<std::string> written, movies;
  if (F == 0) return written;
  {
    std::error_code ec;
    fs::create_directories(dir, ec);
    SF_THROW_IF(!fs::is_directory(dir), "{}: cannot create the overlay folder ({})", dir, ec.message());
  }
  // The posed mesh of the overlay frames, in the world frame.
  std::vector<int64_t> frames;
  for (int64_t t = 0; t < F; t += opt.every) frames.push_back(t);
  const at::Tensor idx = torch::tensor(frames, torch::kLong);
  const at::Tensor poses = motion.poses.to(torch::kDouble).index_select(0, idx);
  const at::Tensor trans = motion.trans.defined() ? motion.trans.to(torch::kDouble).index_select(0, idx)
                                                  : torch::zeros({idx.numel(), 3}, torch::kDouble);
  const at::Tensor betas = motion.betas.defined() ? motion.betas.to(torch::kDouble) : at::Tensor();
  const at::Tensor verts = forward_axis_angle(body, poses, betas, trans).vertices.to(torch::kDouble).contiguous();
  const at::Tensor faces = body.faces.to(torch::kLong).contiguous();

  std::vector<std::string> view_names;
  std::vector<VideoReader> readers;
  for (const auto& v : videos) {
    readers.emplace_back(v);
    view_names.push_back(readers.back().stem());
  }
  std::vector<std::string> cam_names;
  for (const auto& c : cameras) cam_names.push_back(c.name);
  const std::vector<int> view_of = match_cameras(cam_names, view_names);
  OverlayRenderOptions ro;
  ro.alpha = opt.alpha;
  Progress bar("overlay", static_cast<int64_t>(frames.size() * cameras.size()), "images");
  int64_t done = 0;
  for (size_t c = 0; c < cameras.size(); ++c) {
    VideoReader& r = readers[view_of[c]];
    const std::string name = view_names[view_of[c]];
    if (cameras[c].width > 0 && (cameras[c].width != r.width() || cameras[c].height != r.height()))
      log_warn(fmt::format("capture --overlay: {} is {}x{} but the calibration's {} is {}x{}; the overlay may be off",
                           r.path(), r.width(), r.height(), cameras[c].name, cameras[c].width, cameras[c].height));
    cv::VideoWriter movie;
    const std::string movie_path = (fs::path(dir) / (name + ".mp4")).string();
    if (opt.video) {
      const double fps = motion.fps > 0 ? motion.fps / opt.every : 1.0;
      movie.open(movie_path, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), std::max(fps, 1.0),
                 cv::Size(r.width(), r.height()));
      SF_THROW_IF(!movie.isOpened(), "capture --overlay-video: OpenCV cannot write {} (no mp4 encoder?)", movie_path);
    }
    cv::Mat bgr;
    size_t next = 0;
    for (int64_t t = 0; next < frames.size() && r.read(bgr); ++t) {
      if (t != frames[next]) continue;
      const at::Tensor world = verts[static_cast<int64_t>(next)].contiguous();
      const RenderResult out = render_projected_meshes({project_mesh(cameras[c], world, faces)}, image_from_bgr(bgr), ro);
      const std::string png = (fs::path(dir) / fmt::format("{}_{:06d}.png", name, t)).string();
      write_png(out.image, png);
      written.push_back(png);
      if (movie.isOpened()) movie.write(bgr_from_image(out.image));
      ++next;
      bar.set(++done);
    }
    if (next < frames.size())
      log_warn(fmt::format("capture --overlay: {} ended after {} frames; {} overlay frames of it are missing",
                           r.path(), r.position(), frames.size() - next));
    if (movie.isOpened()) {
      movie.release();
      movies.push_back(movie_path);
    }
  }
  bar.finish(fmt::format("{} images in {}", written.size(), dir));
  written.insert(written.end(), movies.begin(), movies.end());
  return written;
}
#else
std::vector<std::string> write_capture_overlays(const std::vector<Camera>&, const std::vector<std::string>&,
                                                const MotionSequence&, const BodyModel&, const std::string&,
                                                const CaptureOverlayOptions&) {
  SF_THROW("capture --overlay: this build has no OpenCV (it reads the videos); install it and rebuild");
}
#endif

}  // namespace skelformer
