#include "skelformer/ik/pose_data.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/ik/bvh_retarget.h"
#include "skelformer/ik/pose_prior.h"
#include "skelformer/io/bvh_io.h"
#include "skelformer/io/motion_io.h"

namespace skelformer {
namespace fs = std::filesystem;

std::vector<std::string> default_validation_clips() {
  return {"01_14", "02_05", "03_02", "05_20", "07_12", "08_11", "09_12"};
}

PoseClip read_pose_clip(const std::string& path, const BodyModel& body, double target_fps) {
  PoseClip c;
  c.name = fs::path(path).stem().string();
  const std::string ext = fs::path(path).extension().string();
  auto step_for = [&](double fps) {
    return fps > 0 && target_fps > 0 ? std::max<int64_t>(1, std::llround(fps / target_fps)) : int64_t{1};
  };
  if (ext == ".bvh") {
    auto bvh = read_bvh(path);
    RetargetOptions ro;
    ro.first = bvh.num_frames > 1 ? 1 : 0;  // the converted CMU files start with an added T-pose frame
    ro.step = step_for(bvh.fps());
    auto m = retarget_bvh(bvh, body, ro, path);
    c.rotations = m.rotations.to(torch::kFloat);
    c.trans = m.trans.to(torch::kFloat);
    c.fps = m.fps;
    c.has_hands = false;
  } else if (ext == ".npz") {
    auto seq = read_amass_npz(path);
    const int64_t step = step_for(seq.fps);
    auto keep = torch::arange(0, seq.num_frames(), step, torch::kLong);
    auto aa = seq.poses.index_select(0, keep).view({-1, 52, 3});
    c.rotations = axis_angle_to_matrix(aa).to(torch::kFloat);
    c.trans = seq.trans.index_select(0, keep).to(torch::kFloat);
    c.fps = seq.fps / static_cast<double>(step);
    c.has_hands = seq.has_finger_poses;  // else training and evaluation draw natural hands
  } else {
    SF_THROW("{}: not a motion file (expected .bvh or AMASS .npz)", path);
  }
  return c;
}

PoseData load_pose_data(const std::vector<std::string>& paths, const BodyModel& body, const PoseDataOptions& opt) {
  std::vector<std::string> files;
  for (const auto& p : paths) {
    SF_THROW_IF(!fs::exists(p), "training data '{}' does not exist", p);
    if (fs::is_directory(p)) {
      for (const auto& e : fs::recursive_directory_iterator(p)) {
        const auto ext = e.path().extension().string();
        if (e.is_regular_file() && (ext == ".bvh" || ext == ".npz")) files.push_back(e.path().string());
      }
    } else {
      files.push_back(p);
    }
  }
  std::sort(files.begin(), files.end());
  SF_THROW_IF(files.empty(), "no .bvh or .npz motion files under the training data paths");
  auto val_names = opt.validation_clips.empty() ? default_validation_clips() : opt.validation_clips;
  PoseData d;
  std::vector<at::Tensor> train, hands;
  std::vector<PoseClip> val;
  Progress progress("read motion", static_cast<int64_t>(files.size()), "clips");
  for (const auto& f : files) {
    auto c = read_pose_clip(f, body, opt.target_fps);
    progress.advance();
    if (std::find(val_names.begin(), val_names.end(), c.name) != val_names.end()) {
      val.push_back(std::move(c));
    } else {
      d.train_clips.push_back(c.name);
      hands.push_back(torch::full({c.rotations.size(0)}, c.has_hands, torch::kBool));
      train.push_back(std::move(c.rotations));
    }
  }
  progress.finish();
  SF_THROW_IF(train.empty(), "no training clips left after holding out the validation clips");
  d.train = torch::cat(train);
  d.train_has_hands = torch::cat(hands);
  if (opt.mirror) {
    d.train = torch::cat({d.train, mirror_rotations(d.train, smplh_flip_permutation())});
    d.train_has_hands = torch::cat({d.train_has_hands, d.train_has_hands});
  }
  // Held-out clips, subsampled evenly to at most max_validation_frames in total.
  int64_t total = 0;
  for (const auto& c : val) total += c.rotations.size(0);
  const int64_t step = opt.max_validation_frames > 0 && total > opt.max_validation_frames
                           ? (total + opt.max_validation_frames - 1) / opt.max_validation_frames
                           : 1;
  for (auto& c : val) {
    auto keep = torch::arange(0, c.rotations.size(0), step, torch::kLong);
    c.rotations = c.rotations.index_select(0, keep);
    c.trans = c.trans.index_select(0, keep);
    c.fps /= static_cast<double>(step);
    d.validation.push_back(std::move(c));
  }
  log_info(fmt::format("pose data: {} training frames from {} clips (mirrored: {}), {} held-out clips", d.train.size(0),
                       d.train_clips.size(), opt.mirror ? "yes" : "no", d.validation.size()));
  return d;
}

}  // namespace skelformer
