// skelformer body info | export | pose | demo: inspect, export and pose SMPL-family body models.
#include <torch/torch.h>

#include <cstdio>
#include <filesystem>

#include "command.h"
#include "skelformer/body/body.h"
#include "skelformer/body/demo_poses.h"
#include "skelformer/body/family_skeleton.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/io/motion_io.h"

namespace skelformer::cli {
namespace {

namespace fs = std::filesystem;

const char* kModelHelp = "body model: 'default' (the open default body) or an SMPL / SMPL+H / SMPL-X .npz file";

int64_t model_bytes(const BodyModel& m) {
  int64_t n = 0;
  for (const auto* t : {&m.v_template, &m.shapedirs, &m.posedirs, &m.J_regressor, &m.weights, &m.faces})
    if (t->defined()) n += t->numel() * int64_t(t->element_size());
  for (const auto& [k, r] : m.keypoint_regressors) n += r.matrix.numel() * int64_t(r.matrix.element_size());
  return n;
}

void print_info(const BodyModel& m) {
  std::printf("model      %s\n", m.name.c_str());
  std::printf("family     %s\n", family_name(m.family).c_str());
  std::printf("gender     %s\n", m.gender.c_str());
  std::printf("vertices   %lld\n", (long long)m.num_vertices());
  std::printf("faces      %lld\n", (long long)m.num_faces());
  std::printf("joints     %lld\n", (long long)m.num_joints());
  std::printf("betas      %lld shape components\n", (long long)m.num_betas());
  const bool pose_correctives = m.has_pose_correctives();
  std::printf("posedirs   %s\n", pose_correctives ? "pose correctives present" : "all zero (plain LBS)");
  std::printf("memory     %.1f MiB (float32 arrays)\n", double(model_bytes(m)) / (1024.0 * 1024.0));
  if (m.keypoint_regressors.empty()) std::printf("regressors none\n");
  for (const auto& [layout, r] : m.keypoint_regressors)
    std::printf("regressor  %s: %lld keypoints\n", layout.c_str(), (long long)r.matrix.size(0));
  std::printf("joint names:\n");
  if (m.num_joints() == family_num_joints(m.family)) {
    const auto& names = family_joint_names(m.family);
    for (size_t j = 0; j < names.size(); ++j)
      std::printf("  %2zu %-16s parent %lld\n", j, names[j].c_str(), (long long)m.parents[j]);
  }
}

// Poses one frame of `seq` (its rows as stored, so a model of the file's family gets every joint; the sequence's
// betas and trans) in float64 -> vertices [V, 3].
at::Tensor pose_frame(const BodyModel& m, const MotionSequence& seq, int64_t frame, const std::string& path) {
  const int64_t F = seq.num_frames();
  SF_THROW_IF(frame < 0 || frame >= F, "{}: frame {} is out of range: the file has {} frames (0..{})", path, frame, F,
              F - 1);
  const auto& rows = seq.poses_as_stored.defined() ? seq.poses_as_stored : seq.poses;
  auto poses = rows.narrow(0, frame, 1).to(at::kDouble);
  auto betas = seq.betas.unsqueeze(0).to(at::kDouble), trans = seq.trans.narrow(0, frame, 1).to(at::kDouble);
  torch::NoGradGuard no_grad;
  return forward_axis_angle(m, poses, betas, trans).vertices[0];
}

int run_body(const std::vector<std::string>& args) {
  CLI::App app{"Body models: inspect, export and pose SMPL / SMPL+H / SMPL-X and the open default body"};
  app.require_subcommand(1);

  std::string info_model = "default";
  auto* info = app.add_subcommand("info", "print the family, gender, sizes, joints and regressors of a model");
  info->add_option("model", info_model, kModelHelp);

  std::string exp_model = "default", exp_out;
  auto* exp = app.add_subcommand("export", "write a model in the SMPL+H npz layout (AMASS / human_body_prior load it)");
  exp->add_option("--model", exp_model, kModelHelp);
  exp->add_option("--out", exp_out, "output .npz")->required();

  std::string pose_model = "default", pose_file, pose_obj;
  int64_t pose_frame_index = 0;
  auto* pose = app.add_subcommand("pose", "pose one frame of an AMASS-layout npz and write the mesh as OBJ");
  pose->add_option("--model", pose_model, kModelHelp);
  pose->add_option("--poses", pose_file, "AMASS-layout npz: poses [F,156] (or 72/165), optional betas, trans")
      ->required();
  pose->add_option("--frame", pose_frame_index, "frame index (0-based)");
  pose->add_option("--obj", pose_obj, "output .obj")->required();

  std::string demo_out;
  auto* demo = app.add_subcommand("demo", "export the default body and pose it at rest and in two AMASS-like poses");
  demo->add_option("--out", demo_out, "output folder")->required();

  if (int rc = parse_args(app, args); rc >= 0) return rc;

  if (info->parsed()) {
    print_info(load_body_model(info_model));
  } else if (exp->parsed()) {
    auto m = load_body_model(exp_model);
    write_body_model_npz(m, exp_out);
    log_info(fmt::format("wrote {} ({} model '{}', V = {}, J = {}, S = {})", exp_out, family_name(m.family), m.name,
                         m.num_vertices(), m.num_joints(), m.num_betas()));
  } else if (pose->parsed()) {
    auto m = load_body_model(pose_model);
    auto seq = read_amass_npz(pose_file);
    auto v = pose_frame(m, seq, pose_frame_index, pose_file);
    write_obj(pose_obj, v, m.faces);
    log_info(fmt::format("wrote {} (frame {} of {}, model '{}')", pose_obj, pose_frame_index, seq.num_frames(),
                         m.name));
  } else if (demo->parsed()) {
    fs::create_directories(demo_out);
    auto m = load_body_model("default");
    const std::string model_path = (fs::path(demo_out) / "default_body.npz").string();
    write_body_model_npz(m, model_path);
    MotionSequence seq;
    seq.poses = demo_poses().to(at::kDouble);
    seq.trans = demo_trans().to(at::kDouble);
    seq.betas = at::zeros({m.num_betas()}, at::kDouble);
    seq.fps = 1.0;
    seq.gender = "neutral";
    const std::string seq_path = (fs::path(demo_out) / "demo_poses.npz").string();
    write_amass_npz(seq_path, seq);
    std::printf("%s\n%s\n", model_path.c_str(), seq_path.c_str());
    const auto names = demo_pose_names();
    for (int64_t i = 0; i < seq.num_frames(); ++i) {
      const std::string obj = (fs::path(demo_out) / (names[i] + ".obj")).string();
      write_obj(obj, pose_frame(m, seq, i, seq_path), m.faces);
      std::printf("%s\n", obj.c_str());
    }
    log_info(fmt::format("demo: default body (V = {}, J = {}) at rest and in {} poses under {}", m.num_vertices(),
                         m.num_joints(), seq.num_frames() - 1, demo_out));
  }
  return 0;
}

}  // namespace

SF_REGISTER_COMMAND("body", "body models: info, export, pose (AMASS npz -> OBJ), demo", run_body);

}  // namespace skelformer::cli
