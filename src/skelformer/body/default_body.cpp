// Assembles the default body from its parts (default_body_internal.h) and caches the result.
#include "skelformer/body/default_body.h"

#include "skelformer/body/default_body_internal.h"
#include "skelformer/core/check.h"

#include <torch/torch.h>

#include <eigen3/Eigen/Core>

#include <chrono>
#include <mutex>

namespace skelformer {
namespace {

using namespace default_body;

constexpr double kGridSpacing = 0.005;  // m, marching-tetrahedra grid
constexpr int kTargetVertices = 10000;

struct Generated {
  std::vector<float> v_template;   // [V*3]
  std::vector<float> shapedirs;    // [V*3*S]
  std::vector<float> j_regressor;  // [J*V]
  std::vector<float> weights;      // [V*J]
  std::vector<int64_t> faces;      // [F*3]
  std::map<std::string, std::pair<std::vector<float>, std::vector<std::string>>> kpreg;  // [K*V], names
  int64_t V = 0, F = 0;
  DefaultBodyInfo info;
};

std::vector<float> dense_rows(const std::vector<std::vector<std::pair<int, double>>>& rows, int64_t V) {
  std::vector<float> out(rows.size() * V, 0.0f);
  for (size_t r = 0; r < rows.size(); ++r) {
    double sum = 0;
    for (const auto& [v, w] : rows[r]) sum += w;
    for (const auto& [v, w] : rows[r]) out[r * V + v] = static_cast<float>(w / sum);
  }
  return out;
}

// Eigen's matrix products run on OpenMP threads in this build, and a parallel product sums in an order that
// depends on the thread count and the machine's load: the generated shape space then differed in its last bits
// between two generations. The generator runs its products on one thread, so the body is the same bits on every
// machine and every run (the cache file and the weights' fingerprint rely on it).
struct SingleThreadedEigen {
  int saved = Eigen::nbThreads();
  SingleThreadedEigen() { Eigen::setNbThreads(1); }
  ~SingleThreadedEigen() { Eigen::setNbThreads(saved); }
};

Generated generate() {
  const auto t0 = std::chrono::steady_clock::now();
  SingleThreadedEigen single_threaded;
  Generated g;
  const Skeleton tmpl = template_skeleton();
  const Surface surf = make_surface(tmpl);
  Mesh mesh = polygonise(surf, kGridSpacing);
  decimate(mesh, kTargetVertices);
  project_to_surface(mesh, surf, 2);
  const std::vector<double> w = skinning_weights(mesh, surf, tmpl);
  const ShapeSpace sh = make_shape_space(mesh, w, tmpl);
  const auto jreg = joint_regressor(mesh, w, sh, tmpl);
  g.V = static_cast<int64_t>(mesh.v.size());
  g.F = static_cast<int64_t>(mesh.f.size());
  for (const Vec3& p : mesh.v)
    for (int c = 0; c < 3; ++c) g.v_template.push_back(static_cast<float>(p[c]));
  for (const auto& f : mesh.f)
    for (int c = 0; c < 3; ++c) g.faces.push_back(f[c]);
  g.shapedirs.assign(sh.dirs.begin(), sh.dirs.end());
  g.weights.assign(w.begin(), w.end());
  g.j_regressor = dense_rows(jreg, g.V);
  for (const std::string layout : {"wholebody65", "h36m17"}) {
    std::vector<Anchor> anchors = layout_anchors(layout);
    snap_anchors_to_surface(anchors, surf, tmpl);
    g.kpreg[layout] = {dense_rows(keypoint_regressor(mesh, w, sh, tmpl, anchors), g.V),
                       layout_keypoint_names(layout)};
  }
  double ymin = 1e9, ymax = -1e9;
  for (const Vec3& p : mesh.v) { ymin = std::min(ymin, p.y); ymax = std::max(ymax, p.y); }
  g.info.vertices = g.V;
  g.info.faces = g.F;
  g.info.volume_m3 = signed_volume(mesh);
  g.info.stature_m = ymax - ymin;
  g.info.variances = sh.variances;
  g.info.generation_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return g;
}

const Generated& cached() {
  static std::once_flag once;
  static Generated g;
  std::call_once(once, [] { g = generate(); });
  return g;
}

at::Tensor to_tensor(const std::vector<float>& v, std::vector<int64_t> shape) {
  return torch::from_blob(const_cast<float*>(v.data()), shape, torch::kFloat32).clone();
}

BodyModel to_model(const Generated& g) {
  BodyModel m;
  m.name = "default";
  m.gender = "neutral";
  m.family = BodyFamily::kSMPLH;
  m.v_template = to_tensor(g.v_template, {g.V, 3});
  m.shapedirs = to_tensor(g.shapedirs, {g.V, 3, kNumBetas});
  m.posedirs = torch::zeros({g.V, 3, 9 * (kNumJoints - 1)}, torch::kFloat32);
  m.J_regressor = to_tensor(g.j_regressor, {kNumJoints, g.V});
  m.weights = to_tensor(g.weights, {g.V, kNumJoints});
  m.faces = torch::from_blob(const_cast<int64_t*>(g.faces.data()), {g.F, 3}, torch::kInt64).clone();
  m.parents = joint_parents();
  for (const auto& [layout, kp] : g.kpreg) {
    KeypointRegressor r;
    r.names = kp.second;
    r.matrix = to_tensor(kp.first, {static_cast<int64_t>(kp.second.size()), g.V});
    m.keypoint_regressors[layout] = r;
  }
  return m;
}

}  // namespace

BodyModel make_default_body() { return to_model(cached()); }

BodyModel make_default_body_uncached() { return to_model(generate()); }

DefaultBodyInfo default_body_info() { return cached().info; }

}  // namespace skelformer
