#include "skelformer/body/body.h"

#include <torch/torch.h>

#include <numeric>

#include "skelformer/body/kinematics.h"
#include "skelformer/core/check.h"
#include "skelformer/core/tensor_npy.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {

namespace {

// Model tensor in the dtype and on the device of `ref` (a no-op when they already match).
at::Tensor like(const at::Tensor& t, const at::Tensor& ref) { return t.to(ref.device(), ref.scalar_type()); }

int64_t numel_of(at::IntArrayRef dims) {
  return std::accumulate(dims.begin(), dims.end(), int64_t(1), std::multiplies<int64_t>());
}

// t [..., inner...] whose leading dims are `lead` (flattened to B), absent ([inner...]) or of one element ->
// [B or 1, inner...].
at::Tensor flatten_batch(const at::Tensor& t, at::IntArrayRef lead, int64_t inner_rank, const char* name,
                         const std::string& ctx) {
  SF_THROW_IF(t.dim() < inner_rank, "{}: {} has shape {}, expected [..., {} trailing dims]", ctx, name,
              shape_string(t.sizes()), inner_rank);
  auto sizes = t.sizes();
  auto t_lead = sizes.slice(0, sizes.size() - inner_rank);
  std::vector<int64_t> out = {1};
  out.insert(out.end(), sizes.end() - inner_rank, sizes.end());
  if (t_lead.equals(lead)) {
    out[0] = numel_of(lead);
  } else {
    SF_THROW_IF(numel_of(t_lead) != 1, "{}: {} has shape {}, whose leading dims {} match neither the pose's {} nor []",
                ctx, name, shape_string(sizes), shape_string(t_lead), shape_string(lead));
  }
  return t.reshape(out);
}

std::vector<int64_t> with_lead(at::IntArrayRef lead, std::initializer_list<int64_t> inner) {
  std::vector<int64_t> s(lead.begin(), lead.end());
  s.insert(s.end(), inner);
  return s;
}

// Pose blend-shape input: vec(R_j - I) for j = 1..J-1, row-major per joint (SMPL's pose feature). [B, 9(J-1)].
at::Tensor pose_feature(const at::Tensor& R) {
  const int64_t B = R.size(0), J = R.size(1);
  auto eye = at::eye(3, R.options());
  return (R.narrow(1, 1, J - 1) - eye).reshape({B, 9 * (J - 1)});
}

}  // namespace

at::Tensor pad_betas(const BodyModel& m, const at::Tensor& betas, const std::string& context) {
  const int64_t S = m.num_betas();
  if (!betas.defined()) return at::zeros({1, S}, m.v_template.options());
  SF_THROW_IF(betas.dim() < 1, "{}: betas is a scalar, expected [..., S'] with S' <= {}", context, S);
  const int64_t s = betas.size(-1);
  SF_THROW_IF(s > S,
              "{}: betas has {} components but body model '{}' has S = {} shape components (betas are never "
              "truncated; pass at most {})",
              context, s, m.name, S, S);
  at::Tensor b = betas.is_floating_point() ? betas : betas.to(at::kFloat);
  if (s == S) return b;
  auto pad_shape = b.sizes().vec();
  pad_shape.back() = S - s;
  return at::cat({b, at::zeros(pad_shape, b.options())}, -1);
}

at::Tensor shaped_vertices(const BodyModel& m, const at::Tensor& betas) {
  const int64_t V = m.num_vertices(), S = m.num_betas();
  auto b = pad_betas(m, betas, "shaped_vertices");
  auto lead = b.sizes().slice(0, b.dim() - 1);
  auto bf = b.reshape({-1, S});
  auto vs = like(m.v_template, bf).reshape({1, V * 3}) + at::matmul(bf, like(m.shapedirs, bf).reshape({V * 3, S}).t());
  return vs.reshape(with_lead(lead, {V, 3}));
}

at::Tensor rest_joints(const BodyModel& m, const at::Tensor& betas) {
  auto vs = shaped_vertices(m, betas);
  return at::matmul(like(m.J_regressor, vs), vs);  // [J, V] @ [..., V, 3]
}

BodyOutput forward(const BodyModel& m, const at::Tensor& rotations, const at::Tensor& betas,
                   const at::Tensor& trans, const ForwardOptions& opt) {
  const std::string ctx = "body forward (model '" + m.name + "')";
  const int64_t J = m.num_joints(), V = m.num_vertices(), S = m.num_betas();
  SF_THROW_IF(!rotations.defined(), "{}: rotations is undefined, expected [B, {}, 3, 3]", ctx, J);
  SF_THROW_IF(!rotations.is_floating_point(), "{}: rotations must be float32 or float64", ctx);
  SF_THROW_IF(rotations.dim() < 3 || rotations.size(-3) != J || rotations.size(-2) != 3 || rotations.size(-1) != 3,
              "{}: rotations has shape {}, expected [B, J={}, 3, 3]", ctx, shape_string(rotations.sizes()), J);
  auto lead = rotations.sizes().slice(0, rotations.dim() - 3);
  const int64_t B = numel_of(lead);
  auto R = rotations.reshape({B, J, 3, 3});

  at::Tensor b = betas.defined() ? flatten_batch(betas, lead, 1, "betas", ctx) : at::Tensor();
  b = like(pad_betas(m, b, ctx), R);  // [Bb, S], Bb in {1, B}
  const int64_t Bb = b.size(0);

  // Shaped rest vertices (needed for the joints either way; cheaper than regressing shapedirs for small Bb).
  auto v_shaped = like(m.v_template, R).reshape({1, V * 3}) +
                  at::matmul(b, like(m.shapedirs, R).reshape({V * 3, S}).t());  // [Bb, 3V]
  auto J_rest = at::matmul(like(m.J_regressor, R), v_shaped.reshape({Bb, V, 3}));  // [Bb, J, 3]

  auto G = forward_kinematics(m.parents, R, J_rest);  // [B, J, 4, 4], without trans
  BodyOutput out;
  at::Tensor t;
  if (trans.defined()) t = like(flatten_batch(trans, lead, 1, "trans", ctx), R);  // [Bt, 3]
  SF_THROW_IF(t.defined() && t.size(1) != 3, "{}: trans has shape {}, expected [B, 3]", ctx,
              shape_string(trans.sizes()));
  auto Gt = G;
  if (t.defined()) {
    // Adds trans to the translation column only: [Bt, 3] -> [Bt, 1, 4, 4].
    Gt = G + at::constant_pad_nd(t.reshape({-1, 1, 3, 1}), {3, 0, 0, 1});
  }
  out.transforms = Gt.reshape(with_lead(lead, {J, 4, 4}));
  out.joints = Gt.narrow(-2, 0, 3).select(-1, 3).reshape(with_lead(lead, {J, 3}));
  out.rest_joints = J_rest.expand({B, J, 3}).reshape(with_lead(lead, {J, 3}));
  if (!opt.vertices) return out;

  at::Tensor v_posed = v_shaped;  // [Bb or B, 3V]
  // Pose blend shapes, unless the basis is all zero (the default body has none): checking costs one pass over
  // posedirs, worth it only when the product it saves is larger (B rows instead of one).
  bool blend = opt.pose_blendshapes && J > 1;
  if (blend && B >= 16) blend = m.has_pose_correctives();
  if (blend) {
    const int64_t P = 9 * (J - 1);
    v_posed = v_shaped + at::matmul(pose_feature(R), like(m.posedirs, R).reshape({V * 3, P}).t());
  }
  v_posed = v_posed.reshape({-1, V, 3});

  // Skinning transforms A_j = G_j [I | -J_rest_j] as 3x4 rows, blended per vertex with the weights.
  auto Rw = G.narrow(-2, 0, 3).narrow(-1, 0, 3);  // [B, J, 3, 3]
  auto tw = G.narrow(-2, 0, 3).select(-1, 3);     // [B, J, 3]
  auto tA = tw - at::matmul(Rw, J_rest.unsqueeze(-1)).squeeze(-1);
  auto A = at::cat({Rw, tA.unsqueeze(-1)}, -1);  // [B, J, 3, 4]
  if (v_posed.size(0) == 1) {
    // One rest mesh for the whole batch: v_b = sum_j w_vj A_bj [x; 1] is a single product
    // K [V, 4J] @ A' [4J, 3B] with K_v,(j,c) = w_vj h_vc, h_v = (x, y, z, 1); no [B, V, 3, 4] intermediate.
    auto h = at::cat({v_posed[0], at::ones({V, 1}, v_posed.options())}, -1);              // [V, 4]
    auto K = (like(m.weights, R).unsqueeze(-1) * h.unsqueeze(1)).reshape({V, 4 * J});   // [V, 4J]
    auto Ap = A.permute({1, 3, 0, 2}).reshape({4 * J, 3 * B});                          // [(j, c), (b, r)]
    auto v = at::matmul(K, Ap).view({V, B, 3}).permute({1, 0, 2});                      // [B, V, 3]
    if (t.defined()) v = v + t.unsqueeze(1);
    out.vertices = v.contiguous().reshape(with_lead(lead, {V, 3}));
    return out;
  }
  auto T = at::matmul(like(m.weights, R), A.reshape({B, J, 12})).reshape({B, V, 3, 4});  // [V, J] @ [B, J, 12]
  auto x = v_posed.select(-1, 0).unsqueeze(-1), y = v_posed.select(-1, 1).unsqueeze(-1),
       z = v_posed.select(-1, 2).unsqueeze(-1);
  auto v = T.select(-1, 3) + T.select(-1, 0) * x + T.select(-1, 1) * y + T.select(-1, 2) * z;  // [B, V, 3]
  if (t.defined()) v = v + t.unsqueeze(1);
  out.vertices = v.reshape(with_lead(lead, {V, 3}));
  return out;
}

BodyFamily pose_family_of_width(int64_t width) {
  for (auto f : {BodyFamily::kSMPL, BodyFamily::kSMPLH, BodyFamily::kSMPLX})
    if (width == 3 * family_num_joints(f)) return f;
  SF_THROW("pose vector has {} values, expected 72 (SMPL), 156 (SMPL+H / AMASS) or 165 (SMPL-X)", width);
}

at::Tensor convert_poses(const at::Tensor& poses, BodyFamily from, BodyFamily to) {
  const int64_t Jf = family_num_joints(from), Jt = family_num_joints(to);
  SF_THROW_IF(poses.dim() < 1 || poses.size(-1) != 3 * Jf, "convert_poses: poses has shape {}, expected [..., {}] ({})",
              shape_string(poses.sizes()), 3 * Jf, family_name(from));
  if (from == to) return poses;
  // Source joint of each target joint; Jf = "none" (a zero row appended to the source).
  std::vector<int64_t> src(Jt, Jf);
  for (int64_t j = 0; j < 22; ++j) src[j] = j;
  if (from == BodyFamily::kSMPLX && to == BodyFamily::kSMPLH)
    for (int64_t j = 22; j < 52; ++j) src[j] = j + 3;
  if (from == BodyFamily::kSMPLH && to == BodyFamily::kSMPLX)
    for (int64_t j = 25; j < 55; ++j) src[j] = j - 3;
  auto lead = poses.sizes().slice(0, poses.dim() - 1);
  auto p = poses.reshape({-1, Jf, 3});
  p = at::cat({p, at::zeros({p.size(0), 1, 3}, p.options())}, 1);
  auto idx = at::tensor(src, at::TensorOptions().dtype(at::kLong)).to(p.device());
  return p.index_select(1, idx).reshape(with_lead(lead, {3 * Jt}));
}

at::Tensor poses_to_rotations(const BodyModel& m, const at::Tensor& poses) {
  const int64_t J = m.num_joints();
  SF_THROW_IF(!poses.defined() || poses.dim() < 1, "body pose (model '{}'): poses is undefined or a scalar, "
              "expected [B, {}]", m.name, 3 * J);
  SF_THROW_IF(!poses.is_floating_point(), "body pose (model '{}'): poses must be float32 or float64", m.name);
  at::Tensor p = poses;
  const int64_t W = poses.size(-1);
  if (W != 3 * J) {
    SF_THROW_IF(J != family_num_joints(m.family),
                "body pose: poses has {} values per frame, expected {} (3 x {} joints of model '{}')", W, 3 * J, J,
                m.name);
    BodyFamily from;
    try {
      from = pose_family_of_width(W);
    } catch (const Error&) {
      SF_THROW("body pose: poses has {} values per frame, expected {} ({} model '{}') or 72 / 156 / 165 (SMPL / "
               "SMPL+H / SMPL-X layouts)", W, 3 * J, family_name(m.family), m.name);
    }
    p = convert_poses(poses, from, m.family);
  }
  auto lead = p.sizes().slice(0, p.dim() - 1);
  return axis_angle_to_matrix(p.reshape(with_lead(lead, {J, 3})));
}

BodyOutput forward_axis_angle(const BodyModel& m, const at::Tensor& poses, const at::Tensor& betas,
                              const at::Tensor& trans, const ForwardOptions& opt) {
  return forward(m, poses_to_rotations(m, poses), betas, trans, opt);
}

at::Tensor joints_axis_angle(const BodyModel& m, const at::Tensor& poses, const at::Tensor& betas,
                             const at::Tensor& trans, bool pose_blendshapes, int64_t batch) {
  SF_THROW_IF(!poses.defined() || poses.dim() != 2, "body joints: poses must be [B, 3J'], got {}",
              poses.defined() ? shape_string(poses.sizes()) : "undefined");
  SF_THROW_IF(batch < 1, "body joints: batch of {} frames", batch);
  const int64_t B = poses.size(0);
  // Per-frame betas and trans are cut with the frames; shared ones ([S], [1, S], [3]) go whole to every batch.
  const bool betas_per_frame = betas.defined() && betas.dim() == 2 && betas.size(0) == B && B > 1;
  const bool trans_per_frame = trans.defined() && trans.dim() == 2 && trans.size(0) == B && B > 1;
  ForwardOptions fo;
  fo.vertices = false;
  fo.pose_blendshapes = pose_blendshapes;
  torch::NoGradGuard no_grad;
  if (B <= batch) return forward_axis_angle(m, poses, betas, trans, fo).joints;
  at::Tensor out;
  for (int64_t a = 0; a < B; a += batch) {
    const int64_t n = std::min(batch, B - a);
    const at::Tensor j = forward_axis_angle(m, poses.narrow(0, a, n), betas_per_frame ? betas.narrow(0, a, n) : betas,
                                            trans_per_frame ? trans.narrow(0, a, n) : trans, fo).joints;
    if (!out.defined()) out = at::empty({B, j.size(1), 3}, j.options());
    out.narrow(0, a, n).copy_(j);
  }
  return out;
}

at::Tensor regress_keypoints(const BodyModel& m, const std::string& layout, const at::Tensor& vertices) {
  auto it = m.keypoint_regressors.find(layout);
  if (it == m.keypoint_regressors.end()) {
    std::string known;
    for (const auto& [k, r] : m.keypoint_regressors) known += (known.empty() ? "" : ", ") + k;
    SF_THROW("regress_keypoints: body model '{}' has no keypoint regressor '{}' (it has: {})", m.name, layout,
             known.empty() ? "none" : known);
  }
  const int64_t V = m.num_vertices();
  SF_THROW_IF(!vertices.defined() || vertices.dim() < 2 || vertices.size(-2) != V || vertices.size(-1) != 3,
              "regress_keypoints: vertices has shape {}, expected [B, V={}, 3]",
              vertices.defined() ? shape_string(vertices.sizes()) : "undefined", V);
  return at::matmul(like(it->second.matrix, vertices), vertices);
}

at::Tensor mesh_volume(const at::Tensor& vertices, const at::Tensor& faces) {
  SF_THROW_IF(vertices.dim() < 2 || vertices.size(-1) != 3, "mesh_volume: vertices has shape {}, expected [B, V, 3]",
              shape_string(vertices.sizes()));
  SF_THROW_IF(faces.dim() != 2 || faces.size(1) != 3, "mesh_volume: faces has shape {}, expected [F, 3]",
              shape_string(faces.sizes()));
  auto f = faces.to(vertices.device(), at::kLong);
  auto a = vertices.index_select(-2, f.select(1, 0)), b = vertices.index_select(-2, f.select(1, 1)),
       c = vertices.index_select(-2, f.select(1, 2));
  return (a * at::cross(b, c, -1)).sum({-2, -1}) / 6.0;
}

}  // namespace skelformer
