#include "skelformer/train/trainer.h"

#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "skelformer/body/body.h"
#include "skelformer/core/batch_parallel.h"
#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/log.h"
#include "skelformer/fit/body_subset.h"
#include "skelformer/geometry/metrics.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/ik/canonical_frame.h"
#include "skelformer/ik/mirroring.h"
#include "skelformer/ik/skeletal_transformer.h"
#include "skelformer/ik/weights.h"
#include "skelformer/train/checkpoint_files.h"
#include "skelformer/train/pose_statistics.h"

namespace skelformer {
namespace fs = std::filesystem;
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

struct LossTerms {
  at::Tensor total, local, global, keypoints, vertices, betas;
};

LossTerms compute_loss(SkelFormer& model, const BodySubset& subset, const TrainingBatch& b, const LossWeights& w) {
  auto out = model->forward(b.input, b.visible);
  auto fk = subset.forward(out.rotations, out.betas);
  LossTerms l;
  l.local = geodesic_distance(out.rotations, b.rotations).mean();
  l.global = geodesic_distance(fk.global_rotations, b.global_rotations).mean();
  namespace F = torch::nn::functional;
  l.keypoints = F::smooth_l1_loss(fk.keypoints * 100.0, b.keypoints * 100.0);
  l.vertices = F::smooth_l1_loss(fk.vertices * 100.0, b.vertices * 100.0);
  l.betas = (out.betas - b.betas).pow(2).mean();
  l.total = w.local_rotation * l.local + w.global_rotation * l.global + w.keypoints * l.keypoints +
            w.vertices * l.vertices + w.betas * l.betas;
  return l;
}

TrainingBatch slice_batch(const TrainingBatch& b, int64_t s, int64_t e) {
  auto sl = [&](const at::Tensor& t) { return t.defined() ? t.slice(0, s, e) : t; };
  return {sl(b.rotations), sl(b.betas), sl(b.global_rotations), sl(b.joints), sl(b.keypoints), sl(b.vertices),
          sl(b.input), sl(b.visible)};
}

// Detached terms times `scale`, added onto `sum` (which may be empty).
void accumulate(LossTerms& sum, const LossTerms& l, double scale) {
  auto add = [&](at::Tensor& acc, const at::Tensor& t) {
    auto v = t.detach() * scale;
    acc = acc.defined() ? acc + v : v;
  };
  add(sum.total, l.total), add(sum.local, l.local), add(sum.global, l.global);
  add(sum.keypoints, l.keypoints), add(sum.vertices, l.vertices), add(sum.betas, l.betas);
}

// The loss of the whole batch and its backward. On the CPU the batch is split like inference
// (core/batch_parallel.h): each thread runs forward and backward of its part, and autograd accumulates the
// parts' gradients into the shared parameters (under its lock). A part's loss is weighted by its share of the
// batch, so the gradient is the whole batch's (every term is a mean over samples). Returns detached terms.
LossTerms loss_and_backward(SkelFormer& model, const BodySubset& subset, const TrainingBatch& b,
                            const LossWeights& w) {
  const int64_t B = b.input.size(0);
  std::vector<LossTerms> parts(std::max(1, at::get_num_threads()));
  const int64_t n = b.input.device().is_cpu()
                        ? for_each_batch_part(B, 32, [&](int64_t i, int64_t s, int64_t e) {
                            auto l = compute_loss(model, subset, slice_batch(b, s, e), w);
                            const double share = static_cast<double>(e - s) / B;
                            (l.total * share).backward();
                            accumulate(parts[i], l, share);
                          })
                        : 0;
  LossTerms sum;
  if (n == 0) {
    auto l = compute_loss(model, subset, b, w);
    l.total.backward();
    accumulate(sum, l, 1.0);
    return sum;
  }
  for (const auto& p : parts)
    if (p.total.defined()) accumulate(sum, p, 1.0);
  return sum;
}

ValidationMetrics validate(SkelFormer& model, const BodySubset& subset, const TrainingBatch& v, int64_t chunk) {
  torch::NoGradGuard ng;
  model->eval();
  ValidationMetrics m;
  const int64_t N = v.input.size(0);
  double sj = 0, sv = 0, sr = 0, sb = 0;
  for (int64_t s = 0; s < N; s += chunk) {
    const int64_t e = std::min(N, s + chunk);
    auto out = model->forward(v.input.slice(0, s, e), v.visible.slice(0, s, e));
    auto fk = subset.forward(out.rotations, out.betas);
    sj += mpjpe_per_sample(fk.joints, v.joints.slice(0, s, e)).sum().item<double>();
    sv += mpjpe_per_sample(fk.vertices, v.vertices.slice(0, s, e)).sum().item<double>();
    auto g = geodesic_distance(out.rotations, v.rotations.slice(0, s, e));  // [n, J]
    sr += g.mean(1).sum().item<double>();
    sb += g.slice(1, 0, 22).mean(1).sum().item<double>();
  }
  model->train();
  m.frames = N;
  m.mpjpe_mm = 1000.0 * sj / N;
  m.mpvpe_mm = 1000.0 * sv / N;
  m.rotation_error_deg = kRadToDeg * sr / N;
  m.body_rotation_error_deg = kRadToDeg * sb / N;
  return m;
}

// The held-out batch of one source (all sources when `source` < 0): evenly subsampled frames, fixed hands and
// per-clip betas, the paper's corruption.
TrainingBatch make_validation_set(const PoseData& data, int source, const BodySubset& subset, const at::Tensor& rest,
                                  int64_t num_betas, int64_t max_frames, at::Device device) {
  torch::manual_seed(20240613);
  std::vector<at::Tensor> rots, betas;
  for (const auto& c : data.validation) {
    auto b = torch::randn({1, num_betas}).expand({c.rotations.size(0), num_betas});  // drawn for every clip
    if (source >= 0 && c.source != source) continue;
    rots.push_back(c.rotations);
    betas.push_back(b);
  }
  auto R = torch::cat(rots), B = torch::cat(betas);
  if (max_frames > 0 && R.size(0) > max_frames) {
    auto keep = torch::linspace(0, R.size(0) - 1, max_frames).round().to(torch::kLong);
    R = R.index_select(0, keep), B = B.index_select(0, keep);
  }
  R = R.clone();
  R.slice(1, 22, 52).copy_(random_hand_poses(R.size(0), rest));
  return make_eval_batch(R.to(device), B.contiguous().to(device), subset, 0.2, 0.02);
}

at::Tensor dataset_mean_pose(const PoseData& data, const at::Tensor& rest) {
  torch::manual_seed(7);
  auto R = data.train;
  if (R.size(0) > 20000) R = R.index_select(0, torch::randperm(R.size(0)).slice(0, 0, 20000));
  R = R.clone();
  // Hands: natural random hands (mirrored by construction: both hands come from the same distribution).
  R.slice(1, 22, 52).copy_(random_hand_poses(R.size(0), rest));
  auto mean = mean_pose(torch::cat({R, mirror_rotations(R, smplh_flip_permutation())}));
  mean[0] = torch::eye(3);  // the body rotation augmentation makes the root's mean meaningless
  return mean;
}

// state.json of a checkpoint, read back for --resume; errors name the file and the member.
struct TrainState {
  int64_t iteration = 0, best_iteration = -1;
  ValidationMetrics best;
};

TrainState read_state(const std::string& path) {
  SF_THROW_IF(!path_exists(path), "train --resume: {} is missing (a checkpoint is last.npz, last.optim.pt and "
              "state.json together); restart without --resume", path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_file(path));
  } catch (const nlohmann::json::exception& e) {
    SF_THROW("train --resume: {}: not valid JSON ({})", path, e.what());
  }
  TrainState st;
  auto get = [&](const char* key, auto& out) {
    auto it = j.find(key);
    SF_THROW_IF(it == j.end() || !it->is_number(), "train --resume: {}: '{}' is missing or not a number", path, key);
    out = it->get<std::decay_t<decltype(out)>>();
  };
  get("iteration", st.iteration);
  get("best_iteration", st.best_iteration);
  get("best_mpvpe_mm", st.best.mpvpe_mm);
  get("best_mpjpe_mm", st.best.mpjpe_mm);
  get("best_rotation_error_deg", st.best.rotation_error_deg);
  SF_THROW_IF(st.iteration < 0, "train --resume: {}: 'iteration' is {} (expected >= 0)", path, st.iteration);
  return st;
}

void write_state(const std::string& path, int64_t iteration, const ValidationMetrics& best, int64_t best_it) {
  nlohmann::json j = {{"iteration", iteration},      {"best_iteration", best_it},
                      {"best_mpvpe_mm", best.mpvpe_mm}, {"best_mpjpe_mm", best.mpjpe_mm},
                      {"best_rotation_error_deg", best.rotation_error_deg}};
  write_file_atomic(path, j.dump(2) + "\n");
}

}  // namespace

void TrainOptions::validate() const {
  SF_THROW_IF(iterations < 1 || batch < 1, "train: iterations and batch must be >= 1");
  SF_THROW_IF(!(lr > 0) || !(lr_min >= 0) || lr_min > lr, "train: need lr > 0 and 0 <= lr_min <= lr");
  SF_THROW_IF(!(warmup_factor > 0 && warmup_factor <= 1) || warmup < 0, "train: warmup_factor in (0, 1], warmup >= 0");
  SF_THROW_IF(weight_decay < 0, "train: weight_decay must be >= 0");
  SF_THROW_IF(validate_every < 1 || checkpoint_every < 1, "train: validate_every and checkpoint_every must be >= 1");
  SF_THROW_IF(out_dir.empty(), "train: an output folder for checkpoints is required");
  SF_THROW_IF(resume && !init_weights.empty(), "train: --resume and --init exclude each other (a resumed run keeps "
                                               "its own start)");
  SF_THROW_IF(device != "auto" && device != "cpu" && device != "cuda", "train: device must be auto, cpu or cuda");
  augment.validate();
}

double learning_rate(const TrainOptions& o, int64_t it) {
  if (it < o.warmup) return o.lr * (o.warmup_factor + (1.0 - o.warmup_factor) * static_cast<double>(it) / o.warmup);
  const double span = std::max<int64_t>(1, o.iterations - o.warmup);
  const double t = std::min(1.0, static_cast<double>(it - o.warmup) / span);
  return o.lr_min + (o.lr - o.lr_min) * 0.5 * (1.0 + std::cos(M_PI * t));
}

TrainSummary train_skelformer(const SkelFormerOptions& model_opt_in, const TrainOptions& opt, const BodyModel& body,
                              const PoseData& data) {
  opt.validate();
  SF_THROW_IF(body.num_joints() != kSmplhJoints, "train: the body must have the SMPL+H skeleton (52 joints)");
  at::Device device = at::kCPU;
  if (opt.device == "cuda" || (opt.device == "auto" && torch::cuda::is_available())) {
    SF_THROW_IF(!torch::cuda::is_available(), "train: --device cuda but this LibTorch has no usable CUDA device");
    device = at::kCUDA;
  }
  {
    std::error_code ec;
    fs::create_directories(opt.out_dir, ec);
    SF_THROW_IF(ec || !fs::is_directory(opt.out_dir), "{}: cannot create the training output folder (--out): {}",
                opt.out_dir, ec ? ec.message() : std::string("it exists and is not a folder"));
  }
  const std::string last = opt.out_dir + "/last.npz", last_optim = opt.out_dir + "/last.optim.pt",
                    state_path = opt.out_dir + "/state.json", best_path = opt.out_dir + "/best.npz";
  // A run killed while writing a checkpoint left it committed (finished here) or not (discarded: the previous
  // checkpoint is whole), and perhaps the temporaries of atomic writes (removed).
  recover_checkpoint(opt.out_dir, {"last.npz", "last.optim.pt", "state.json", "best.npz"});

  SkelFormerOptions mo = model_opt_in;
  BodySubset subset(body, opt.layout, opt.loss_vertices);
  mo.num_keypoints = static_cast<int>(body.keypoint_regressors.at(opt.layout).matrix.size(0));
  mo.num_joints = static_cast<int>(body.num_joints());
  mo.validate("model options");
  subset.to(device);
  auto rest = rest_joints(body, torch::zeros({1, body.num_betas()})).squeeze(0).to(torch::kFloat).cpu();

  WeightsMeta meta;
  meta.options = mo;
  meta.layout = opt.layout;
  meta.body_name = body.name;
  meta.body_fingerprint = body_fingerprint(body);
  meta.parents = body.parents;
  meta.info = opt.info;

  SkelFormer model(mo, body.parents);
  int64_t start = 0, best_it = -1;
  ValidationMetrics best;
  best.mpvpe_mm = 1e30;
  SF_THROW_IF(opt.resume && !path_exists(last) && path_exists(opt.out_dir + "/last.pt"),
              "train --resume: {}/last.pt is a checkpoint of an earlier version (weights format 1); convert it with "
              "`skelformer data upgrade-weights {}/last.pt --out {}` and resume again", opt.out_dir, opt.out_dir, last);
  if (opt.resume && path_exists(last)) {
    auto w = load_skelformer_weights(last);
    SF_THROW_IF(w.meta.options.to_json() != mo.to_json(),
                "train --resume: {} was trained with other model options ({} vs {})", last, w.meta.options.to_json(),
                mo.to_json());
    model = w.model;
    const TrainState st = read_state(state_path);
    // The weights record their iteration in `info` (" iterations=N"); a checkpoint whose files come from
    // different iterations (an interrupted run of a version that replaced them one by one) is refused.
    const auto at = w.meta.info.rfind(" iterations=");
    SF_THROW_IF(at != std::string::npos && w.meta.info.substr(at) != fmt::format(" iterations={}", st.iteration),
                "train --resume: {} holds{} but {} says iteration {}: the checkpoint's files are from different "
                "iterations; restart without --resume", last, w.meta.info.substr(at), state_path, st.iteration);
    SF_THROW_IF(!path_exists(last_optim), "train --resume: {} is missing (a checkpoint is last.npz, last.optim.pt and "
                "state.json together); restart without --resume", last_optim);
    start = st.iteration;
    best_it = st.best_iteration;
    best = st.best;
    log_info(fmt::format("train: resuming {} at iteration {}", last, start));
  } else if (!opt.init_weights.empty()) {
    auto w = load_skelformer_weights(opt.init_weights);
    SF_THROW_IF(w.meta.layout != opt.layout, "train --init: {} expects layout '{}', training uses '{}'",
                opt.init_weights, w.meta.layout, opt.layout);
    SF_THROW_IF(w.meta.body_fingerprint != meta.body_fingerprint,
                "train --init: {} was trained for body '{}', whose skeleton differs from '{}'", opt.init_weights,
                w.meta.body_name, body.name);
    torch::manual_seed(opt.seed);
    // Keeps its mean pose and canonical-frame reference. Other options are only allowed as per-joint layers
    // added to a shared model (grow_per_joint checks that and says what differs).
    const bool grow = w.meta.options.to_json() != mo.to_json();
    try {
      model = grow ? grow_per_joint(w.model, mo) : w.model;
    } catch (const Error& e) {
      SF_THROW("train --init: {}: {}", opt.init_weights, e.what());
    }
    log_info(fmt::format("train: starting from {} ({}){}", opt.init_weights, w.meta.info,
                         grow ? ", shared layers copied to every joint" : ""));
  } else {
    torch::manual_seed(opt.seed);
    model = SkelFormer(mo, body.parents);
    model->set_mean_pose(dataset_mean_pose(data, rest));
    {
      torch::NoGradGuard ng;
      auto eye = torch::eye(3).expand({1, mo.num_joints, 3, 3}).contiguous().to(device);
      auto rest_kp = subset.forward(eye, torch::zeros({1, mo.num_betas}, eye.options())).keypoints[0];
      model->set_canonical_frame(rest_kp.cpu(), canonical_frame_weights(opt.layout));
    }
  }
  model->to(device);
  model->train();
  torch::optim::AdamW optimizer(model->parameters(),
                                torch::optim::AdamWOptions(opt.lr).weight_decay(opt.weight_decay));
  if (start > 0 && path_exists(last_optim)) {
    torch::serialize::InputArchive a;
    a.load_from(last_optim);
    optimizer.load(a);
  }
  // One validation set per source with held-out clips (each of validation_frames frames); the best model is the
  // one with the lowest mean MPVPE over them, so a large source does not outvote a small one.
  std::vector<TrainingBatch> vals;
  std::vector<std::string> val_names;
  if (data.sources.empty()) {
    if (!data.validation.empty())
      vals.push_back(make_validation_set(data, -1, subset, rest, mo.num_betas, opt.validation_frames, device)),
          val_names.push_back("held-out");
  } else {
    for (size_t s = 0; s < data.sources.size(); ++s) {
      if (data.sources[s].held_out_clips == 0) continue;
      vals.push_back(make_validation_set(data, static_cast<int>(s), subset, rest, mo.num_betas,
                                         opt.validation_frames, device));
      val_names.push_back(data.sources[s].name);
    }
  }
  const bool have_val = !vals.empty();
  const at::Tensor part_masks =
      opt.augment.part_drop > 0 ? part_drop_masks(body.keypoint_regressors.at(opt.layout).names) : at::Tensor();

  // One checkpoint = last.npz + last.optim.pt + state.json of one iteration, replaced together
  // (train/checkpoint_files.h).
  auto save = [&](int64_t it) {
    meta.info = opt.info + fmt::format(" iterations={}", it);
    commit_checkpoint(opt.out_dir, [&](const std::string& dir) {
      save_skelformer_weights(dir + "/last.npz", model, meta);
      torch::serialize::OutputArchive a;
      optimizer.save(a);
      std::ostringstream bytes;
      a.save_to(bytes);
      write_file_atomic(dir + "/last.optim.pt", bytes.str());
      write_state(dir + "/state.json", it, best, best_it);
    });
  };

  TrainSummary sum;
  const auto t0 = std::chrono::steady_clock::now();
  const int64_t total = opt.iterations;
  std::vector<double> losses;
  Progress progress("train", total, "it", 2.0);
  progress.resume_at(start);
  int64_t it = start;
  double window_loss = 0;
  int64_t window_n = 0;
  auto window_t = std::chrono::steady_clock::now();
  for (; it < total; ++it) {
    torch::manual_seed(opt.seed * 1000003ull + static_cast<uint64_t>(it));
    const double lr = learning_rate(opt, it);
    for (auto& g : optimizer.param_groups()) static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr);
    auto batch = make_training_batch(data, opt.batch, subset, rest, mo.num_betas, opt.augment, device, part_masks);
    optimizer.zero_grad();
    auto l = loss_and_backward(model, subset, batch, opt.loss);
    optimizer.step();
    const double loss = l.total.item<double>();
    SF_THROW_IF(!std::isfinite(loss), "train: the loss became {} at iteration {}", loss, it);
    losses.push_back(loss);
    window_loss += loss, ++window_n;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - window_t).count();
    const double sps = window_n * opt.batch / std::max(elapsed, 1e-9);
    progress.set(it + 1, fmt::format("loss {:.4f} (rot {:.4f}/{:.4f} kp {:.3f} v {:.3f} b {:.3f}) lr {:.2e} {:.0f} samples/s",
                                     loss, l.local.item<double>(), l.global.item<double>(), l.keypoints.item<double>(),
                                     l.vertices.item<double>(), l.betas.item<double>(), lr, sps));
    if (window_n >= 50) window_loss = 0, window_n = 0, window_t = std::chrono::steady_clock::now();
    const bool last_it = it + 1 == total;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const bool out_of_time = opt.time_limit_s > 0 && wall > opt.time_limit_s;
    if (have_val && ((it + 1) % opt.validate_every == 0 || last_it || out_of_time)) {
      ValidationMetrics m;
      for (size_t v = 0; v < vals.size(); ++v) {
        auto mv = validate(model, subset, vals[v], 512);
        if (vals.size() > 1)
          log_info(fmt::format("validation at {} on '{}': MPJPE {:.1f} mm, MPVPE {:.1f} mm, rotation error {:.2f} deg "
                               "(body {:.2f})",
                               it + 1, val_names[v], mv.mpjpe_mm, mv.mpvpe_mm, mv.rotation_error_deg,
                               mv.body_rotation_error_deg));
        const double n = static_cast<double>(vals.size());
        m.mpjpe_mm += mv.mpjpe_mm / n, m.mpvpe_mm += mv.mpvpe_mm / n;
        m.rotation_error_deg += mv.rotation_error_deg / n, m.body_rotation_error_deg += mv.body_rotation_error_deg / n;
        m.frames += mv.frames;
      }
      const bool better = m.mpvpe_mm < best.mpvpe_mm;
      log_info(fmt::format("validation at {}{}: MPJPE {:.1f} mm, MPVPE {:.1f} mm (loss vertices), rotation error "
                           "{:.2f} deg (body {:.2f}){}",
                           it + 1, vals.size() > 1 ? " (mean over sources)" : "", m.mpjpe_mm, m.mpvpe_mm,
                           m.rotation_error_deg, m.body_rotation_error_deg, better ? "  [best]" : ""));
      if (better) {
        best = m, best_it = it + 1;
        meta.info = opt.info + fmt::format(" iterations={}", it + 1);
        save_skelformer_weights(best_path, model, meta);
      }
    }
    if ((it + 1) % opt.checkpoint_every == 0 || last_it || out_of_time) save(it + 1);
    if (out_of_time) {
      log_info(fmt::format("train: time limit of {:.0f} s reached at iteration {}", opt.time_limit_s, it + 1));
      ++it;
      break;
    }
  }
  progress.finish();
  if (!have_val) save_skelformer_weights(best_path, model, meta);
  sum.iterations = it;
  sum.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  sum.samples_per_second = (it - start) * opt.batch / std::max(sum.wall_seconds, 1e-9);
  if (!losses.empty()) {
    const size_t n = std::max<size_t>(1, losses.size() / 10);
    for (size_t i = 0; i < n; ++i) sum.first_loss += losses[i] / n, sum.last_loss += losses[losses.size() - 1 - i] / n;
  }
  sum.best = best;
  sum.best_iteration = best_it;
  return sum;
}

}  // namespace skelformer
