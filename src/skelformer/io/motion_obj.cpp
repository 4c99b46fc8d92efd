#include "skelformer/io/motion_obj.h"

#include <torch/torch.h>

#include <algorithm>
#include <filesystem>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/io/body_model_io.h"

namespace skelformer {

std::string obj_frame_name(const ObjSequenceOptions& o, int64_t f, int64_t num_frames) {
  const int width = std::max<int>(6, static_cast<int>(std::to_string(std::max<int64_t>(num_frames - 1, 0)).size()));
  return fmt::format("{}_{:0{}d}.obj", o.stem, f, width);
}

std::vector<std::string> write_obj_sequence(const std::string& dir, const MotionSequence& motion,
                                            const BodyModel& body, const ObjSequenceOptions& o) {
  const int64_t F = motion.num_frames();
  SF_THROW_IF(F < 1, "OBJ export to {}: the motion has no frames", dir);
  SF_THROW_IF(o.batch < 1, "OBJ export to {}: batch must be >= 1", dir);
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  SF_THROW_IF(ec || !std::filesystem::is_directory(dir), "OBJ export: cannot create the folder {}: {}", dir,
              ec ? ec.message() : "not a folder");
  torch::NoGradGuard no_grad;
  // The rows as stored, so a model of the file's own family gets every joint (as `body pose` does).
  const auto& rows = motion.poses_as_stored.defined() ? motion.poses_as_stored : motion.poses;
  auto betas = motion.betas.numel() > 0 ? motion.betas.to(torch::kDouble).view({-1})
                                        : torch::zeros({body.num_betas()}, torch::kDouble);  // shared by the frames
  std::vector<std::string> paths;
  for (int64_t first = 0; first < F; first += o.batch) {
    const int64_t n = std::min(o.batch, F - first);
    auto out = forward_axis_angle(body, rows.narrow(0, first, n).to(torch::kDouble), betas,
                                  motion.trans.narrow(0, first, n).to(torch::kDouble));
    for (int64_t i = 0; i < n; ++i) {
      const auto path = (std::filesystem::path(dir) / obj_frame_name(o, first + i, F)).string();
      write_obj(path, out.vertices[i], body.faces);
      paths.push_back(path);
    }
  }
  return paths;
}

}  // namespace skelformer
