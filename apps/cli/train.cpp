// skelformer train: trains the skeletal transformer on mocap (AMASS npz / BVH) plus synthetic poses, or
// (--evaluate) measures a weights file on the held-out clips under the paper's protocol.
#include <torch/torch.h>

#include "command.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/runtime/skelformer_options.h"
#include "skelformer/ik/weights.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/train/evaluation.h"
#include "skelformer/train/pose_data.h"
#include "skelformer/train/trainer.h"

namespace skelformer::cli {
namespace {

void print_eval(const std::string& label, const EvalMetrics& m) {
  std::printf("%-16s frames %lld  clips %lld  MPJPE %.1f mm  MPVPE %.1f mm  PA-MPVPE %.1f mm  rotation error %.2f deg "
              "(body joints %.2f)\n",
              label.c_str(), static_cast<long long>(m.frames), static_cast<long long>(m.clips), m.mpjpe_mm,
              m.mpvpe_mm, m.pa_mpvpe_mm, m.rotation_error_deg, m.body_rotation_error_deg);
  std::printf("%-16s MPVPE breakdown: body vertices %.1f mm; pose only %.1f mm, shape only %.1f mm; translation error %.1f mm\n",
              "", m.mpvpe_body_mm, m.mpvpe_pose_only_mm, m.mpvpe_shape_only_mm, m.trans_error_mm);
  if (!m.region_mpvpe_mm.empty()) {
    std::string t;
    for (const auto& [region, mm] : m.region_mpvpe_mm) t += fmt::format("{}{} {:.1f}", t.empty() ? "" : ", ", region, mm);
    std::printf("%-16s body vertices by region (mm): %s\n", "", t.c_str());
  }
  if (m.noise_estimate_mm >= 0)
    std::printf("%-16s keypoint noise estimated by the pose refinement: %.1f mm per axis (mean over clips)\n", "",
                m.noise_estimate_mm);
  auto list = [](const std::vector<double>& v) {
    std::string s;
    for (size_t j = 0; j < v.size(); ++j) s += fmt::format("{}{:.1f}", j ? " " : "", v[j]);
    return s;
  };
  std::printf("%-16s rotation error per joint (deg, SMPL+H order): %s\n", "", list(m.joint_rotation_error_deg).c_str());
  std::printf("%-16s the mean pose's error per joint (deg):         %s\n", "",
              list(m.mean_pose_joint_rotation_error_deg).c_str());
}

int run_train(const std::vector<std::string>& args) {
  CLI::App app{"Train the skeletal transformer (or evaluate weights with --evaluate)"};
  std::vector<std::string> data;
  std::string out, config = "cpu", body_name = "default", evaluate, val_clips;
  TrainOptions t;
  PoseDataOptions pd;
  double occlusion = 0.2, noise = 0.02;
  int64_t eval_frames = 0;
  bool eval_no_fit = false, eval_refine_hands = false, eval_mirror_only = false, eval_recorded_hands = false;
  int eval_pose_iterations = SolveOptions{}.pose_iterations;
  double eval_pose_prior = SolveOptions{}.pose_prior;
  double eval_shape_prior = SolveOptions{}.shape_prior;
  app.add_option("--data", data, "AMASS npz / BVH files or folders (repeatable)");
  app.add_option("--out", out, "checkpoint folder (last.npz, last.optim.pt, state.json, best.npz)");
  app.add_option("--config", config, "model preset (paper, cpu) or a JSON config file")->capture_default_str();
  app.add_option("--body", body_name, "body model: 'default' or an SMPL+H-layout npz")->capture_default_str();
  app.add_option("--layout", t.layout, "input keypoint layout (the body needs its regressor)")->capture_default_str();
  app.add_option("--iterations", t.iterations, "training iterations")->capture_default_str();
  app.add_option("--batch", t.batch, "batch size")->capture_default_str();
  app.add_option("--lr", t.lr, "peak learning rate (AdamW)")->capture_default_str();
  app.add_option("--warmup", t.warmup, "warm-up iterations (from lr * 1e-4)")->capture_default_str();
  app.add_option("--lr-min", t.lr_min, "final learning rate of the cosine decay")->capture_default_str();
  app.add_option("--weight-decay", t.weight_decay, "AdamW weight decay")->capture_default_str();
  app.add_option("--synthetic", t.augment.synthetic_fraction, "share of synthetic poses per batch")->capture_default_str();
  app.add_option("--limb-mix", t.augment.limb_mix,
                 "per limb and data sample, the probability that the limb comes from another data frame")
      ->capture_default_str();
  app.add_option("--part-drop", t.augment.part_drop,
                 "per sample, the probability that both hands, one hand, both feet or one side are missing")
      ->capture_default_str();
  app.add_option("--data-weights", pd.source_weights,
                 "sampling weight of each --data path, in order (default: proportional to its frames)")
      ->delimiter(',');
  app.add_option("--max-fit-loss", pd.max_fit_loss, "drop clips whose stated fit_loss is larger")->capture_default_str();
  app.add_option("--max-joint-speed", pd.max_joint_speed, "drop frames where a body joint turns faster (rad/s)")
      ->capture_default_str();
  app.add_option("--occlusion-max", t.augment.occlusion_max, "max per-sample occlusion rate")->capture_default_str();
  app.add_option("--noise-max", t.augment.noise_max_m, "max per-sample noise sigma (m)")->capture_default_str();
  app.add_option("--outliers", t.augment.outlier_prob, "per-keypoint outlier probability")->capture_default_str();
  app.add_option("--tilt-max", t.augment.tilt_max_deg, "max body tilt (degrees; yaw is uniform)")->capture_default_str();
  app.add_option("--shape-std", t.augment.shape_std, "std of the random betas")->capture_default_str();
  app.add_option("--loss-vertices", t.loss_vertices, "vertices in the vertex loss (0 = all)")->capture_default_str();
  app.add_option("--validate-every", t.validate_every, "iterations between validations")->capture_default_str();
  app.add_option("--checkpoint-every", t.checkpoint_every, "iterations between checkpoints")->capture_default_str();
  app.add_option("--validation-frames", t.validation_frames, "held-out frames per validation")->capture_default_str();
  app.add_option("--validation-clips", val_clips,
                 "comma-separated clip names or patterns ('*_d03_*') to hold out (default: CMU list and three AIST++ "
                 "dancers)");
  app.add_option("--fps", pd.target_fps, "subsample clips to about this frame rate")->capture_default_str();
  app.add_option("--seed", t.seed, "random seed")->capture_default_str();
  app.add_option("--device", t.device, "auto | cpu | cuda")->capture_default_str();
  app.add_option("--time-limit", t.time_limit_s, "stop after this many seconds (0 = no limit)")->capture_default_str();
  app.add_flag("--resume", t.resume, "continue from --out/last.npz");
  app.add_option("--init", t.init_weights, "start from these weights with a new optimiser and lr schedule (same options, or the same with "
                 "per_joint_head / per_joint_ffn added: the shared layers are copied to every joint)")
      ->excludes("--resume");
  app.add_option("--evaluate", evaluate, "evaluate this weights file on the held-out clips instead of training");
  app.add_option("--eval-occlusion", occlusion, "evaluation occlusion rate")->capture_default_str();
  app.add_option("--eval-noise", noise, "evaluation noise sigma (m)")->capture_default_str();
  app.add_option("--eval-shape-prior", eval_shape_prior, "solve's shape prior in the evaluation (m^2)")
      ->capture_default_str();
  app.add_flag("--eval-no-fit", eval_no_fit, "evaluate the network alone (no root, shape or pose fit)");
  app.add_option("--eval-pose-iterations", eval_pose_iterations, "solve's pose refinement steps in the evaluation")
      ->capture_default_str();
  app.add_option("--eval-pose-prior", eval_pose_prior, "solve's pose prior in the evaluation (m^2/rad^2; 0 = adaptive)")
      ->capture_default_str();
  app.add_flag("--eval-refine-hands", eval_refine_hands, "refine the finger joints too in the evaluation");
  app.add_flag("--eval-recorded-hands", eval_recorded_hands,
               "keep the clips' own hands (rest for BVH) instead of random natural hands where a clip has no finger capture");
  app.add_flag("--eval-mirror-only", eval_mirror_only, "evaluate with the mirror test only");
  std::string eval_hide;
  app.add_option("--eval-hide", eval_hide, "a body part missing in every evaluation frame (hands, left_hand, feet, "
                 "left_side, ...), as in BODY_25-type input");
  app.add_option("--eval-frames", eval_frames, "max frames per held-out clip (0 = all)")->capture_default_str();
  if (int rc = parse_args(app, args); rc >= 0) return rc;
  SF_THROW_IF(data.empty(), "train: give --data (AMASS npz / BVH files or folders)");
  if (!val_clips.empty()) {
    size_t s = 0;
    while (s <= val_clips.size()) {
      size_t e = val_clips.find(',', s);
      if (e == std::string::npos) e = val_clips.size();
      if (e > s) pd.validation_clips.push_back(val_clips.substr(s, e - s));
      s = e + 1;
    }
  }
  auto body = load_body_model(body_name);
  pd.max_validation_frames = 0;  // keep whole held-out clips; subsampling happens at use
  auto poses = load_pose_data(data, body, pd);

  if (!evaluate.empty()) {
    auto w = load_skelformer_weights(evaluate);
    IkSolver solver(w, body, evaluate);
    EvalOptions eo;
    eo.occlusion = occlusion;
    eo.noise_m = noise;
    eo.max_frames_per_clip = eval_frames;
    eo.solve.refine_root = eo.solve.fit_shape = !eval_no_fit;
    eo.solve.shape_prior = eval_shape_prior;
    eo.solve.pose_iterations = eval_no_fit ? 0 : eval_pose_iterations;
    eo.solve.pose_prior = eval_pose_prior;
    eo.solve.refine_hands = eval_refine_hands;
    eo.recorded_hands = eval_recorded_hands;
    eo.hide_part = eval_hide;
    // Each source's held-out clips on their own (CMU and AIST++ are reported apart).
    for (size_t si = 0; si < poses.sources.size(); ++si) {
      std::vector<PoseClip> clips;
      for (const auto& c : poses.validation)
        if (c.source == static_cast<int>(si)) clips.push_back(c);
      if (clips.empty()) continue;
      std::printf("evaluation of %s on %zu held-out clips of '%s', occlusion %.0f %%, noise sigma %.0f mm, %s hands%s\n",
                  evaluate.c_str(), clips.size(), poses.sources[si].name.c_str(), 100 * occlusion, 1000 * noise,
                  eval_recorded_hands ? "recorded" : "random natural",
                  eval_hide.empty() ? "" : fmt::format(", {} missing", eval_hide).c_str());
      eo.solve.mirror_test = true;
      print_eval("mirror test", evaluate_solver(solver, clips, eo));
      if (eval_mirror_only) continue;
      eo.solve.mirror_test = false;
      print_eval("no mirror test", evaluate_solver(solver, clips, eo));
    }
    return 0;
  }
  SF_THROW_IF(out.empty(), "train: give --out FOLDER for the checkpoints");
  t.out_dir = out;
  auto mo = load_skelformer_options(config);
  std::string data_list;
  for (const auto& d : data) data_list += (data_list.empty() ? "" : ",") + d;
  t.info = fmt::format("preset={} data={} clips={} frames={} batch={} seed={}", mo.preset, data_list,
                       poses.train_clips.size(), poses.train.size(0), t.batch, t.seed);
  auto s = train_skelformer(mo, t, body, poses);
  std::printf("trained %lld iterations in %.0f s (%.0f samples/s); loss %.4f -> %.4f\n",
              static_cast<long long>(s.iterations), s.wall_seconds, s.samples_per_second, s.first_loss, s.last_loss);
  if (s.best_iteration >= 0)
    std::printf("best validation at %lld: MPJPE %.1f mm, MPVPE %.1f mm, rotation error %.2f deg -> %s/best.npz\n",
                static_cast<long long>(s.best_iteration), s.best.mpjpe_mm, s.best.mpvpe_mm, s.best.rotation_error_deg,
                out.c_str());
  return 0;
}

}  // namespace
SF_REGISTER_COMMAND("train", "train the skeletal transformer (IK) on mocap + synthetic poses", run_train);
}  // namespace skelformer::cli
