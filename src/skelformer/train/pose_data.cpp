#include "skelformer/train/pose_data.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fnmatch.h>

#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/ik/mirroring.h"
#include "skelformer/io/bvh_io.h"
#include "skelformer/io/motion_io.h"
#include "skelformer/train/bvh_retarget.h"

namespace skelformer {
namespace fs = std::filesystem;

std::vector<std::string> default_validation_clips() {
  // CMU: one clip per subject. AIST++: every clip of three of its 28 dancers (about 10 % of its frames).
  return {"01_14", "02_05", "03_02", "05_20", "07_12", "08_11", "09_12", "*_d03_*", "*_d13_*", "*_d26_*"};
}

bool clip_matches(const std::string& name, const std::vector<std::string>& patterns) {
  for (const auto& p : patterns) {
    if (p == name) return true;
    if (p.find_first_of("*?") != std::string::npos && fnmatch(p.c_str(), name.c_str(), 0) == 0) return true;
  }
  return false;
}

PoseClip read_pose_clip(const std::string& path, const BodyModel& body, double target_fps) {
  PoseClip c;
  c.fit_loss = std::nan("");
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
    c.fit_loss = seq.fit_loss;
  } else {
    SF_THROW("{}: not a motion file (expected .bvh or AMASS .npz)", path);
  }
  return c;
}

at::Tensor good_frames(const PoseClip& c, const PoseDataOptions& opt) {
  const int64_t F = c.rotations.size(0);
  auto good = torch::ones({F}, torch::kBool);
  if (F < 2 || !(c.fps > 0)) return good;
  auto R = c.rotations.slice(1, 0, 22);
  auto joint_speed = geodesic_distance(R.slice(0, 1, F), R.slice(0, 0, F - 1)).amax(1) * c.fps;  // [F-1] rad/s
  auto root_speed = (c.trans.slice(0, 1, F) - c.trans.slice(0, 0, F - 1)).norm(2, -1) * c.fps;  // [F-1] m/s
  auto bad_step = (joint_speed > opt.max_joint_speed).logical_or(root_speed > opt.max_root_speed);
  // A bad step marks both of its frames.
  good.slice(0, 1, F).logical_and_(bad_step.logical_not());
  good.slice(0, 0, F - 1).logical_and_(bad_step.logical_not());
  return good;
}

std::vector<std::string> motion_files(const std::string& p) {
  SF_THROW_IF(!fs::exists(p), "motion data '{}' does not exist", p);
  std::vector<std::string> files;
  if (fs::is_directory(p)) {
    for (const auto& e : fs::recursive_directory_iterator(p)) {
      const auto ext = e.path().extension().string();
      if (e.is_regular_file() && (ext == ".bvh" || ext == ".npz")) files.push_back(e.path().string());
    }
  } else {
    files.push_back(p);
  }
  std::sort(files.begin(), files.end());
  return files;
}

namespace {

std::string source_name(const std::string& path) {
  auto p = fs::path(path);
  if (p.filename().empty()) p = p.parent_path();  // "dir/" -> "dir"
  return fs::is_directory(p) ? p.filename().string() : p.stem().string();
}

// Drops the bad frames of a clip (kept clips) and says why a clip is dropped whole ("" when kept).
std::string check_clip(PoseClip& c, const PoseDataOptions& opt, int64_t& dropped_frames) {
  if (std::isfinite(c.fit_loss) && c.fit_loss > opt.max_fit_loss)
    return fmt::format("{} (fit_loss {:.1f} > {:.1f})", c.name, c.fit_loss, opt.max_fit_loss);
  auto good = good_frames(c, opt);
  const int64_t F = good.size(0), n_bad = F - good.sum().item<int64_t>();
  if (F == 0 || n_bad > opt.max_bad_frame_share * F)
    return fmt::format("{} ({} of {} frames too fast)", c.name, n_bad, F);
  if (n_bad > 0) {
    auto keep = good.nonzero().squeeze(1);
    c.rotations = c.rotations.index_select(0, keep);
    c.trans = c.trans.index_select(0, keep);
    dropped_frames += n_bad;
  }
  return "";
}

}  // namespace

PoseData load_pose_data(const std::vector<std::string>& paths, const BodyModel& body, const PoseDataOptions& opt) {
  SF_THROW_IF(!opt.source_weights.empty() && opt.source_weights.size() != paths.size(),
              "pose data: {} source weights for {} data paths (give one per path, or none)", opt.source_weights.size(),
              paths.size());
  for (double w : opt.source_weights)
    SF_THROW_IF(!(w >= 0) || !std::isfinite(w), "pose data: source weights must be finite and >= 0, got {}", w);
  std::vector<std::vector<std::string>> files;
  int64_t n_files = 0;
  for (const auto& p : paths) {
    files.push_back(motion_files(p));
    n_files += static_cast<int64_t>(files.back().size());
  }
  if (n_files == 0) {
    std::string list;
    for (const auto& p : paths) list += (list.empty() ? "" : ", ") + p;
    SF_THROW("{}: no .bvh or .npz motion files (expected motion clips in the training data paths)", list);
  }
  const auto val_names = opt.validation_clips.empty() ? default_validation_clips() : opt.validation_clips;
  PoseData d;
  std::vector<at::Tensor> train, hands;
  std::vector<PoseClip> val;
  Progress progress("read motion", n_files, "clips");
  int64_t offset = 0;
  double weight_sum = 0;
  for (size_t si = 0; si < paths.size(); ++si) {
    PoseSource src;
    src.name = source_name(paths[si]);
    std::vector<at::Tensor> rots, hand;
    for (const auto& f : files[si]) {
      auto c = read_pose_clip(f, body, opt.target_fps);
      c.source = static_cast<int>(si);
      progress.advance();
      auto why = check_clip(c, opt, src.dropped_frames);
      if (!why.empty()) {
        src.dropped_clips.push_back(why);
        continue;
      }
      ++src.clips;
      if (clip_matches(c.name, val_names)) {
        ++src.held_out_clips;
        val.push_back(std::move(c));
      } else {
        d.train_clips.push_back(c.name);
        hand.push_back(torch::full({c.rotations.size(0)}, c.has_hands, torch::kBool));
        rots.push_back(std::move(c.rotations));
      }
    }
    at::Tensor R = rots.empty() ? torch::zeros({0, kSmplhJoints, 3, 3}) : torch::cat(rots);
    at::Tensor H = hand.empty() ? torch::zeros({0}, torch::kBool) : torch::cat(hand);
    if (opt.mirror && R.size(0) > 0) {
      R = torch::cat({R, mirror_rotations(R, smplh_flip_permutation())});
      H = torch::cat({H, H});
    }
    src.begin = offset;
    src.end = offset += R.size(0);
    src.weight = opt.source_weights.empty() ? static_cast<double>(R.size(0)) : opt.source_weights[si];
    if (R.size(0) == 0) src.weight = 0;
    weight_sum += src.weight;
    train.push_back(R);
    hands.push_back(H);
    d.sources.push_back(std::move(src));
  }
  progress.finish();
  SF_THROW_IF(offset == 0, "no training clips left after the quality checks and holding out the validation clips");
  SF_THROW_IF(!(weight_sum > 0), "pose data: every source with training frames has weight 0");
  d.train = torch::cat(train);
  d.train_has_hands = torch::cat(hands);
  for (auto& s : d.sources) {
    s.weight /= weight_sum;
    log_info(fmt::format("pose data: source '{}': {} clips ({} held out), {} training frames{}, sampling share {:.3f}; "
                         "dropped {} clips and {} frames",
                         s.name, s.clips, s.held_out_clips, s.end - s.begin, opt.mirror ? " (mirrored)" : "", s.weight,
                         s.dropped_clips.size(), s.dropped_frames));
    for (const auto& why : s.dropped_clips) log_info(fmt::format("pose data: dropped {}", why));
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

at::Tensor draw_training_frames(const PoseData& data, int64_t n) {
  const int64_t N = data.train.size(0);
  if (data.sources.size() <= 1) return torch::randint(N, {n}, torch::kLong);
  std::vector<double> w, begin, count;
  for (const auto& s : data.sources) {
    w.push_back(s.weight);
    begin.push_back(static_cast<double>(s.begin));
    count.push_back(static_cast<double>(s.end - s.begin));
  }
  auto dopt = torch::TensorOptions().dtype(torch::kDouble);
  auto which = torch::multinomial(torch::tensor(w, dopt), n, /*replacement=*/true);
  auto b = torch::tensor(begin, dopt).index_select(0, which), c = torch::tensor(count, dopt).index_select(0, which);
  auto idx = (b + torch::floor(torch::rand({n}, dopt) * c)).to(torch::kLong);
  return torch::minimum(idx, (b + c - 1).to(torch::kLong));  // rand() < 1, but guard the rounding
}

}  // namespace skelformer
