#include "skelformer/body/body_model.h"

#include <cmath>

#include <torch/torch.h>

#include "skelformer/core/check.h"
#include "skelformer/core/tensor_npy.h"

namespace skelformer {

std::string family_name(BodyFamily f) {
  switch (f) {
    case BodyFamily::kSMPL: return "smpl";
    case BodyFamily::kSMPLH: return "smplh";
    case BodyFamily::kSMPLX: return "smplx";
  }
  SF_CHECK(false);
  return "";
}

int64_t family_num_joints(BodyFamily f) {
  switch (f) {
    case BodyFamily::kSMPL: return 24;
    case BodyFamily::kSMPLH: return 52;
    case BodyFamily::kSMPLX: return 55;
  }
  SF_CHECK(false);
  return 0;
}

int64_t BodyModel::num_vertices() const { return v_template.defined() ? v_template.size(0) : 0; }
int64_t BodyModel::num_joints() const { return int64_t(parents.size()); }
int64_t BodyModel::num_betas() const { return shapedirs.defined() && shapedirs.dim() == 3 ? shapedirs.size(2) : 0; }
int64_t BodyModel::num_faces() const { return faces.defined() ? faces.size(0) : 0; }

namespace {

void check_finite(const at::Tensor& t, const std::string& what, const char* name) {
  SF_THROW_IF(!t.is_floating_point(), "{}: {} must be a floating-point tensor, got {}", what, name,
              std::string(c10::toString(t.scalar_type())));
  if (t.numel() == 0) return;
  // Finite iff its smallest and largest entries are (both reductions propagate NaN): two passes over the data
  // without the bool tensor of isfinite(), which for the default body's 38 MB of pose correctives was most of
  // the start-up's validation.
  const double lo = t.amin().item<double>(), hi = t.amax().item<double>();
  SF_THROW_IF(!std::isfinite(lo) || !std::isfinite(hi), "{}: {} contains NaN or Inf", what, name);
}

}  // namespace

void BodyModel::validate(const std::string& what) const {
  const std::string ctx = what.empty() ? "body model '" + name + "'" : what;
  const int64_t J = num_joints();
  SF_THROW_IF(J < 1, "{}: parents is empty (expected one entry per joint)", ctx);
  check_shape(v_template, {"V", 3}, "v_template", ctx);
  const int64_t V = v_template.size(0);
  SF_THROW_IF(V < 1, "{}: v_template has no vertices", ctx);
  check_shape(shapedirs, {{"V", V}, 3, "S"}, "shapedirs", ctx);
  check_shape(posedirs, {{"V", V}, 3, {"9*(J-1)", 9 * (J - 1)}}, "posedirs", ctx);
  check_shape(J_regressor, {{"J", J}, {"V", V}}, "J_regressor", ctx);
  check_shape(weights, {{"V", V}, {"J", J}}, "weights", ctx);
  check_shape(faces, {"F", 3}, "faces", ctx);
  for (auto [t, n] : {std::pair{&v_template, "v_template"}, {&shapedirs, "shapedirs"}, {&posedirs, "posedirs"},
                      {&J_regressor, "J_regressor"}, {&weights, "weights"}})
    check_finite(*t, ctx, n);
  SF_THROW_IF(at::isFloatingType(faces.scalar_type()), "{}: faces must be integer, got {}", ctx,
              std::string(c10::toString(faces.scalar_type())));
  if (faces.numel() > 0) {
    int64_t lo = faces.min().item<int64_t>(), hi = faces.max().item<int64_t>();
    SF_THROW_IF(lo < 0 || hi >= V, "{}: faces index vertices {}..{}, expected 0..{} (V = {})", ctx, lo, hi, V - 1, V);
  }
  SF_THROW_IF(parents[0] != -1, "{}: parents[0] = {}, expected -1 (the root)", ctx, parents[0]);
  for (int64_t j = 1; j < J; ++j)
    SF_THROW_IF(parents[j] < 0 || parents[j] >= j,
                "{}: parents[{}] = {}, expected 0..{} (parents must precede children)", ctx, j, parents[j], j - 1);
  // Rows of the weights must be convex combinations; tolerate float32 rounding of stored files.
  auto wsum = weights.sum(1).to(at::kDouble);
  double werr = (wsum - 1.0).abs().max().item<double>();
  SF_THROW_IF(werr > 1e-3, "{}: weights rows sum to 1 +- {:.3g}, expected 1 (LBS weights per vertex)", ctx, werr);
  SF_THROW_IF(weights.min().item<double>() < -1e-6, "{}: weights has negative entries (min {:.3g})", ctx,
              weights.min().item<double>());
  for (const auto& [layout, reg] : keypoint_regressors) {
    const std::string n = "keypoint regressor '" + layout + "' matrix";
    check_shape(reg.matrix, {"K", {"V", V}}, n, ctx);
    check_finite(reg.matrix, ctx, n.c_str());
    SF_THROW_IF(int64_t(reg.names.size()) != reg.matrix.size(0),
                "{}: keypoint regressor '{}' has {} names for {} rows", ctx, layout, reg.names.size(),
                reg.matrix.size(0));
  }
}

bool BodyModel::has_pose_correctives() const {
  return posedirs.defined() && posedirs.numel() > 0 &&
         (posedirs.amax().item<double>() != 0 || posedirs.amin().item<double>() != 0);
}

BodyModel BodyModel::to(at::Device dev) const {
  BodyModel m = *this;
  auto mv = [&](at::Tensor& t) {
    if (t.defined()) t = t.to(dev);
  };
  mv(m.v_template);
  mv(m.shapedirs);
  mv(m.posedirs);
  mv(m.J_regressor);
  mv(m.weights);
  mv(m.faces);
  for (auto& [k, r] : m.keypoint_regressors) mv(r.matrix);
  return m;
}

at::Device BodyModel::device() const { return v_template.defined() ? v_template.device() : at::Device(at::kCPU); }

}  // namespace skelformer
