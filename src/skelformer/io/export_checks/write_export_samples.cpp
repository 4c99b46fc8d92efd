// write_export_samples DIR: the files the export checks open in other tools (ctest: export_gltf_validator,
// export_blender_import). The synthetic Z-up test motion (io/export_test_motion.h) on the default body, moved into
// the export frame (auto up, floor on) and written as DIR/motion.bvh (centimetres), DIR/motion.glb, and
// DIR/expected.json: fps, frames, the joint names, the BVH's units per metre and the body's FK joints in the export
// frame ("joints" [F][J][3], metres), which the exported files must reproduce, and every 250th posed vertex at three
// frames ("vertex_samples": [{frame, points [N][3]}]) for the glb's skinned mesh.
#include <torch/torch.h>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "skelformer/body/body.h"
#include "skelformer/body/family_skeleton.h"
#include "skelformer/core/file_io.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/io/export_frame.h"
#include "skelformer/io/export_test_motion.h"
#include "skelformer/io/motion_bvh.h"
#include "skelformer/io/motion_gltf.h"

int main(int argc, char** argv) {
  using namespace skelformer;
  if (argc != 2) {
    std::fprintf(stderr, "usage: write_export_samples DIR\n");
    return 2;
  }
  try {
    const std::filesystem::path dir = argv[1];
    std::filesystem::create_directories(dir);
    const auto body = load_body_model("default");
    const auto motion = export_testing::z_up_motion(12, 30.0);
    const auto frame = export_frame_for_motion(motion, body, {});
    const auto exported = to_export_frame(motion, body, frame);
    BvhExportOptions bo;
    write_bvh((dir / "motion.bvh").string(), motion_to_bvh(exported, body, bo));
    write_glb((dir / "motion.glb").string(), motion_to_skinned_animation(exported, body));
    ForwardOptions fo;
    fo.vertices = false;
    auto joints = apply_export_frame(frame, forward_axis_angle(body, motion.poses, motion.betas, motion.trans, fo).joints)
                      .contiguous();
    const int64_t F = joints.size(0), J = joints.size(1);
    auto ja = joints.accessor<double, 3>();
    nlohmann::json rows = nlohmann::json::array();
    for (int64_t f = 0; f < F; ++f) {
      nlohmann::json fr = nlohmann::json::array();
      for (int64_t j = 0; j < J; ++j) fr.push_back({ja[f][j][0], ja[f][j][1], ja[f][j][2]});
      rows.push_back(fr);
    }
    // Posed vertices (every 250th) at a few frames, in the export frame, for the skinned mesh check.
    auto verts = apply_export_frame(frame, forward_axis_angle(body, motion.poses, motion.betas, motion.trans).vertices)
                     .contiguous();
    auto va = verts.accessor<double, 3>();
    nlohmann::json samples = nlohmann::json::array();
    for (int64_t f : {int64_t(0), F / 2, F - 1}) {
      nlohmann::json pts = nlohmann::json::array();
      for (int64_t v = 0; v < verts.size(1); v += 250) pts.push_back({va[f][v][0], va[f][v][1], va[f][v][2]});
      samples.push_back({{"frame", f}, {"points", pts}});
    }
    nlohmann::json doc = {{"fps", motion.fps},
                          {"frames", F},
                          {"names", family_joint_names(body.family)},
                          {"bvh_units_per_metre", bo.units_per_metre},
                          {"export_frame", frame.describe()},
                          {"joints", rows},
                          {"vertex_samples", samples}};
    write_file_atomic((dir / "expected.json").string(), doc.dump());
    std::printf("write_export_samples: %s/{motion.bvh, motion.glb, expected.json} (%lld frames; %s)\n",
                dir.string().c_str(), (long long)F, frame.describe().c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "write_export_samples: %s\n", e.what());
    return 1;
  }
}
