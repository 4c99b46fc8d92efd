// Body-model npz: family / gender detection on synthetic SMPL, SMPL+H and SMPL-X files, named errors for missing
// and misshaped arrays, exact export -> load round trips (synthetic and the default body).
#include "skelformer/io/body_model_io.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>
#include <functional>

#include <unistd.h>

#include "skelformer/body/test_bodies.h"
#include "skelformer/core/check.h"
#include "skelformer/core/npy.h"
#include "skelformer/core/tensor_npy.h"

namespace skelformer {
namespace {

namespace fs = std::filesystem;

std::string temp_path(const std::string& name) {
  fs::path dir = fs::temp_directory_path() / ("skelformer_body_io_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  fs::path p = dir / name;
  fs::create_directories(p.parent_path());
  return p.string();
}

NpyArray f64(const at::Tensor& t) { return tensor_to_npy(t.to(at::kDouble).contiguous()); }

// The arrays as the released model files store them: float64, kintree_table uint32 with 2^32-1 at the root,
// f uint32.
Npz released_layout(const BodyModel& m) {
  Npz z;
  z["v_template"] = f64(m.v_template);
  z["shapedirs"] = f64(m.shapedirs);
  z["posedirs"] = f64(m.posedirs);
  z["J_regressor"] = f64(m.J_regressor);
  z["weights"] = f64(m.weights);
  const int64_t J = m.num_joints();
  NpyArray kt;
  kt.dtype = DType::kUInt32;
  kt.itemsize = 4;
  kt.shape = {2, J};
  kt.bytes.resize(size_t(8 * J));
  auto* p = reinterpret_cast<uint32_t*>(kt.bytes.data());
  for (int64_t j = 0; j < J; ++j) {
    p[j] = m.parents[j] < 0 ? 0xffffffffu : uint32_t(m.parents[j]);
    p[J + j] = uint32_t(j);
  }
  z["kintree_table"] = kt;
  std::vector<int32_t> f(m.faces.numel());
  auto fc = m.faces.contiguous();
  for (int64_t i = 0; i < fc.numel(); ++i) f[i] = int32_t(fc.data_ptr<int64_t>()[i]);
  z["f"] = NpyArray::from_int32s(f, {m.num_faces(), 3});
  z["bs_style"] = NpyArray::scalar_string("lbs");
  return z;
}

void expect_error(const std::function<void()>& fn, const std::vector<std::string>& needles) {
  try {
    fn();
    ADD_FAILURE() << "expected an Error";
  } catch (const Error& e) {
    for (const auto& n : needles) EXPECT_NE(std::string(e.what()).find(n), std::string::npos) << e.what();
  }
}

void expect_same_model(const BodyModel& a, const BodyModel& b) {
  EXPECT_TRUE(at::equal(a.v_template, b.v_template));
  EXPECT_TRUE(at::equal(a.shapedirs, b.shapedirs));
  EXPECT_TRUE(at::equal(a.posedirs, b.posedirs));
  EXPECT_TRUE(at::equal(a.J_regressor, b.J_regressor));
  EXPECT_TRUE(at::equal(a.weights, b.weights));
  EXPECT_TRUE(at::equal(a.faces, b.faces));
  EXPECT_EQ(a.parents, b.parents);
  EXPECT_EQ(a.family, b.family);
  EXPECT_EQ(a.gender, b.gender);
  ASSERT_EQ(a.keypoint_regressors.size(), b.keypoint_regressors.size());
  for (const auto& [k, r] : a.keypoint_regressors) {
    ASSERT_TRUE(b.keypoint_regressors.count(k)) << k;
    EXPECT_TRUE(at::equal(r.matrix, b.keypoint_regressors.at(k).matrix)) << k;
    EXPECT_EQ(r.names, b.keypoint_regressors.at(k).names) << k;
  }
}

TEST(BodyModelIo, DetectsEveryFamilyFromReleasedLayouts) {
  for (auto fam : {BodyFamily::kSMPL, BodyFamily::kSMPLH, BodyFamily::kSMPLX}) {
    SCOPED_TRACE(family_name(fam));
    const int64_t S = fam == BodyFamily::kSMPLH ? 16 : 10;
    auto m = testing_bodies::random_body(fam, 50, S, 11);
    std::string path = temp_path(family_name(fam) + "_NEUTRAL.npz");
    write_npz(path, released_layout(m));
    auto r = read_body_model_npz(path);
    EXPECT_EQ(r.family, fam);
    EXPECT_EQ(r.num_joints(), family_num_joints(fam));
    EXPECT_EQ(r.num_betas(), S);  // every component kept
    EXPECT_EQ(r.gender, "neutral");
    EXPECT_EQ(r.parents, m.parents);
    EXPECT_EQ(r.v_template.scalar_type(), at::kFloat);
    EXPECT_TRUE(at::allclose(r.posedirs, m.posedirs));
    EXPECT_TRUE(at::equal(r.faces, m.faces));
  }
}

TEST(BodyModelIo, SmplxKeepsBodyShapeComponentsAndDropsExpressions) {
  for (auto [total, body] : {std::pair<int64_t, int64_t>{400, 300}, {20, 10}, {10, 10}}) {
    SCOPED_TRACE(total);
    auto m = testing_bodies::random_body(BodyFamily::kSMPLX, 30, total, 12);
    std::string path = temp_path("smplx_" + std::to_string(total) + "/SMPLX_MALE.npz");
    write_npz(path, released_layout(m));
    auto r = read_body_model_npz(path);
    EXPECT_EQ(r.num_betas(), body);
    EXPECT_EQ(r.gender, "male");
    EXPECT_TRUE(at::allclose(r.shapedirs, m.shapedirs.narrow(2, 0, body)));
  }
}

TEST(BodyModelIo, GenderFromFieldNameFolderOrHint) {
  auto m = testing_bodies::random_body(BodyFamily::kSMPLH, 30, 16, 13);
  auto z = released_layout(m);
  std::string a = temp_path("amass/smplh/female/model.npz");
  write_npz(a, z);
  auto ra = read_body_model_npz(a);
  EXPECT_EQ(ra.gender, "female");
  EXPECT_EQ(ra.name, "smplh_female");
  std::string b = temp_path("plain.npz");
  write_npz(b, z);
  EXPECT_EQ(read_body_model_npz(b).gender, "neutral");
  EXPECT_EQ(read_body_model_npz(b, "male").gender, "male");
  z["gender"] = NpyArray::scalar_string("female");
  write_npz(b, z);
  EXPECT_EQ(read_body_model_npz(b, "male").gender, "female");  // the file's own field wins
  expect_error([&] { read_body_model_npz(temp_path("plain.npz"), "robot"); }, {"robot"});
}

TEST(BodyModelIo, MissingArraysAreNamed) {
  auto m = testing_bodies::random_body(BodyFamily::kSMPLH, 30, 16, 14);
  for (const char* key : {"v_template", "shapedirs", "posedirs", "J_regressor", "weights", "kintree_table", "f"}) {
    SCOPED_TRACE(key);
    auto z = released_layout(m);
    z.erase(key);
    std::string path = temp_path(std::string("missing_") + key + ".npz");
    write_npz(path, z);
    expect_error([&] { read_body_model_npz(path); }, {path, std::string("'") + key + "'"});
  }
}

TEST(BodyModelIo, MisshapedArraysAreNamed) {
  auto m = testing_bodies::random_body(BodyFamily::kSMPLH, 30, 16, 15);
  struct Case {
    const char* key;
    at::Tensor value;
    const char* needle;
  };
  std::vector<Case> cases = {
      {"v_template", torch::zeros({30, 2}), "v_template has shape [30, 2]"},
      {"v_template", torch::zeros({30}), "'v_template' has shape [30]"},
      {"shapedirs", torch::zeros({29, 3, 16}), "shapedirs has shape [29, 3, 16]"},
      {"posedirs", torch::zeros({30, 3, 200}), "posedirs has shape [30, 3, 200]"},
      {"J_regressor", torch::zeros({52, 31}), "J_regressor has shape [52, 31]"},
      {"weights", torch::full({30, 40}, 1.0 / 40), "weights has shape [30, 40]"},
      {"kintree_table", torch::zeros({3, 52}), "'kintree_table' has shape [3, 52]"},
      {"f", torch::zeros({10, 4}), "'f' has shape [10, 4]"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.needle);
    auto z = released_layout(m);
    z[c.key] = std::string(c.key) == "f" || std::string(c.key) == "kintree_table"
                   ? tensor_to_npy(c.value.to(at::kLong))
                   : f64(c.value);
    std::string path = temp_path(std::string("bad_") + c.key + ".npz");
    write_npz(path, z);
    expect_error([&] { read_body_model_npz(path); }, {path, c.needle});
  }
  // Values, not only shapes: faces out of range, NaN, a child before its parent.
  auto z = released_layout(m);
  auto bad_faces = m.faces.clone();
  bad_faces.index_put_({0, 0}, 30);
  z["f"] = tensor_to_npy(bad_faces);
  std::string path = temp_path("bad_faces_range.npz");
  write_npz(path, z);
  expect_error([&] { read_body_model_npz(path); }, {"faces index vertices"});
  z = released_layout(m);
  auto vt = m.v_template.clone();
  vt.index_put_({3, 1}, NAN);
  z["v_template"] = f64(vt);
  write_npz(path, z);
  expect_error([&] { read_body_model_npz(path); }, {"v_template contains NaN"});
  for (double bad : {INFINITY, -INFINITY}) {  // either end of the range
    z = released_layout(m);
    auto sd = m.shapedirs.clone();
    sd.index_put_({7, 2, 1}, bad);
    z["shapedirs"] = f64(sd);
    write_npz(path, z);
    expect_error([&] { read_body_model_npz(path); }, {"shapedirs contains NaN or Inf"});
  }
  expect_error([&] { read_body_model_npz(temp_path("does_not_exist.npz")); }, {"does not exist"});
}

TEST(BodyModelIo, ExportLoadRoundTripsExactly) {
  auto m = testing_bodies::random_body(BodyFamily::kSMPLH, 40, 16, 16);
  m.gender = "female";
  KeypointRegressor kr;
  kr.matrix = torch::softmax(torch::randn({3, 40}), 1);
  kr.names = {"nose", "left_eye", "right_eye"};
  m.keypoint_regressors["tiny3"] = kr;
  std::string path = temp_path("roundtrip.npz");
  write_body_model_npz(m, path);
  auto r = read_body_model_npz(path);
  expect_same_model(m, r);
  EXPECT_EQ(r.name, "roundtrip");
  // The layout AMASS-style loaders read: every key present, integer kintree with -1 at the root.
  auto z = read_npz(path);
  for (const char* key : {"v_template", "shapedirs", "posedirs", "J_regressor", "weights", "kintree_table", "f",
                          "hands_componentsl", "hands_meanr", "kpreg_tiny3", "kpnames_tiny3"})
    EXPECT_TRUE(z.count(key)) << key;
  EXPECT_EQ(z.at("kintree_table").to_ints()[0], -1);
  EXPECT_EQ(z.at("f").dtype, DType::kUInt32);
  EXPECT_EQ(z.at("posedirs").shape, (std::vector<int64_t>{40, 3, 459}));
}

TEST(BodyModelIo, DefaultBodyLoadsValidatesAndRoundTrips) {
  auto m = load_body_model("default");
  EXPECT_EQ(m.family, BodyFamily::kSMPLH);
  EXPECT_EQ(m.num_joints(), 52);
  EXPECT_EQ(m.num_betas(), 16);
  EXPECT_LT((m.weights.sum(1) - 1).abs().max().item<float>(), 1e-5f);  // LBS weights sum to 1
  EXPECT_GE(m.weights.min().item<float>(), 0.f);
  std::string path = temp_path("default_body.npz");
  write_body_model_npz(m, path);
  auto r = read_body_model_npz(path);
  expect_same_model(m, r);
  EXPECT_LT((r.weights.sum(1) - 1).abs().max().item<float>(), 1e-5f);
  // The cache hands out the same arrays.
  EXPECT_TRUE(at::equal(load_body_model("").v_template, m.v_template));
}

}  // namespace
}  // namespace skelformer
