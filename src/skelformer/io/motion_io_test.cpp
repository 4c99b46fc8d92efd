#include "skelformer/io/motion_io.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/npy.h"
#include "skelformer/core/tensor_npy.h"

namespace skelformer {
namespace {

std::string tmp(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("sf_motion_" + name)).string();
}

TEST(MotionIo, RoundTripsTheIkResultsContract) {
  MotionSequence m;
  m.poses = torch::randn({5, 156}, torch::kDouble);
  m.trans = torch::randn({5, 3}, torch::kDouble);
  m.betas = torch::randn({16}, torch::kDouble);
  m.betas_per_frame = torch::randn({5, 16});
  m.joints = torch::randn({5, 52, 3});
  m.fps = 30.0;
  const auto path = tmp("results.npz");
  write_amass_npz(path, m);
  auto npz = read_npz(path);
  for (const char* k : {"poses", "betas", "betas_per_frame", "trans", "mocap_framerate", "gender", "joints"})
    EXPECT_TRUE(npz.count(k)) << k;
  EXPECT_FALSE(npz.count("vertices"));
  EXPECT_EQ(npz.at("gender").to_strings()[0], "neutral");
  auto back = read_amass_npz(path);
  EXPECT_TRUE(torch::allclose(back.poses, m.poses));
  EXPECT_TRUE(torch::allclose(back.betas, m.betas));
  EXPECT_TRUE(torch::allclose(back.joints, m.joints));
  EXPECT_DOUBLE_EQ(back.fps, 30.0);
  EXPECT_EQ(back.source_layout, "smplh");
  EXPECT_TRUE(back.has_finger_poses);
  EXPECT_FALSE(back.keypoint_error.defined());
}

TEST(MotionIo, ASequenceWithoutFingerPosesReadsBackWithoutThem) {
  MotionSequence m;
  m.poses = torch::randn({4, 156}, torch::kDouble);
  m.poses.slice(1, 66, 156).zero_();
  m.trans = torch::randn({4, 3}, torch::kDouble);
  m.betas = torch::zeros({16}, torch::kDouble);
  m.fps = 30.0;
  m.has_finger_poses = false;
  const auto path = tmp("nofingers.npz");
  write_amass_npz(path, m);
  auto npz = read_npz(path);
  EXPECT_FALSE(npz.count("poses"));
  EXPECT_FALSE(npz.count("pose_hand"));
  auto back = read_amass_npz(path);
  EXPECT_FALSE(back.has_finger_poses);
  EXPECT_TRUE(torch::allclose(back.poses, m.poses));
  EXPECT_TRUE(torch::allclose(back.trans, m.trans));
}

TEST(MotionIo, KeepsThePerFrameKeypointErrorWithItsMissingFrames) {
  MotionSequence m;
  m.poses = torch::zeros({3, 156}, torch::kDouble);
  m.trans = torch::zeros({3, 3}, torch::kDouble);
  m.betas = torch::zeros({16}, torch::kDouble);
  m.keypoint_error = torch::tensor({0.01f, NAN, 0.2f});  // frame 1: no visible keypoint
  const auto path = tmp("kperr.npz");
  write_amass_npz(path, m);
  auto back = read_amass_npz(path);
  ASSERT_TRUE(back.keypoint_error.defined());
  EXPECT_TRUE(torch::isnan(back.keypoint_error[1]).item<bool>());
  EXPECT_FLOAT_EQ(back.keypoint_error[2].item<float>(), 0.2f);
  m.keypoint_error = torch::tensor({0.01f, 0.02f});  // wrong length
  EXPECT_THROW(write_amass_npz(path, m), Error);
  m.keypoint_error = torch::tensor({0.01f, -1.0f, 0.0f});  // negative
  EXPECT_THROW(write_amass_npz(path, m), Error);
  m.keypoint_error = torch::tensor({0.01f, INFINITY, 0.0f});
  EXPECT_THROW(write_amass_npz(path, m), Error);
}

TEST(MotionIo, ConvertsSmplAndSmplxLayouts) {
  auto smpl = torch::arange(2 * 72, torch::kDouble).view({2, 72});
  auto h = poses_to_smplh(smpl, "smpl");
  ASSERT_EQ(h.sizes(), (std::vector<int64_t>{2, 156}));
  EXPECT_TRUE(torch::equal(h.slice(1, 0, 66), smpl.slice(1, 0, 66)));
  EXPECT_EQ(h.slice(1, 66).abs().sum().item<double>(), 0.0);
  auto smplx = torch::arange(2 * 165, torch::kDouble).view({2, 165});
  auto hx = poses_to_smplh(smplx, "smplx");
  EXPECT_TRUE(torch::equal(hx.slice(1, 66), smplx.slice(1, 75)));  // jaw and eyes dropped
  EXPECT_THROW(poses_to_smplh(torch::zeros({2, 100}), "odd"), Error);
  // A file keeps its rows as stored, for posing a model of its own family with every joint.
  Npz npz;
  npz["poses"] = tensor_to_npy(smpl);
  npz["betas"] = tensor_to_npy(torch::randn({1, 10}, torch::kDouble));  // [1, S] is one shape
  const auto path = tmp("smpl.npz");
  write_npz(path, npz);
  auto m = read_amass_npz(path);
  EXPECT_EQ(m.source_layout, "smpl");
  EXPECT_FALSE(m.has_finger_poses);
  EXPECT_TRUE(torch::equal(m.poses, h));
  EXPECT_TRUE(torch::equal(m.poses_as_stored, smpl));
  EXPECT_EQ(m.betas.sizes(), (std::vector<int64_t>{10}));
  EXPECT_EQ(m.trans.sizes(), (std::vector<int64_t>{2, 3}));
}

TEST(MotionIo, ReadsSplitSmplxFilesAndReportsMissingArrays) {
  Npz npz;
  npz["root_orient"] = tensor_to_npy(torch::randn({4, 3}, torch::kDouble));
  npz["pose_body"] = tensor_to_npy(torch::randn({4, 63}, torch::kDouble));
  npz["mocap_frame_rate"] = NpyArray::scalar_double(60.0);
  npz["betas"] = tensor_to_npy(torch::randn({10}, torch::kDouble));
  const auto path = tmp("split.npz");
  write_npz(path, npz);
  auto m = read_amass_npz(path);
  EXPECT_EQ(m.poses.sizes(), (std::vector<int64_t>{4, 156}));
  EXPECT_FALSE(m.has_finger_poses);  // no pose_hand: the zero fingers are not a capture
  EXPECT_EQ(m.betas.size(0), 10);  // never padded or truncated here
  EXPECT_DOUBLE_EQ(m.fps, 60.0);
  EXPECT_TRUE(std::isnan(m.fit_loss));  // not stated
  npz["fit_loss"] = NpyArray::scalar_double(2.5);  // AIST++ files state their fit residual
  write_npz(path, npz);
  EXPECT_DOUBLE_EQ(read_amass_npz(path).fit_loss, 2.5);
  // Without betas: none (S = 0), and none written back.
  npz.erase("betas");
  write_npz(path, npz);
  m = read_amass_npz(path);
  EXPECT_EQ(m.betas.numel(), 0);
  write_amass_npz(path, m);
  EXPECT_FALSE(read_npz(path).count("betas"));
  Npz empty;
  empty["trans"] = tensor_to_npy(torch::zeros({4, 3}));
  write_npz(path, empty);
  try {
    read_amass_npz(path);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing array 'poses'"), std::string::npos) << e.what();
  }
  Npz no_frames;  // a 0-frame clip is refused when read, naming the file
  no_frames["poses"] = tensor_to_npy(torch::zeros({0, 156}, torch::kDouble));
  no_frames["trans"] = tensor_to_npy(torch::zeros({0, 3}, torch::kDouble));
  write_npz(path, no_frames);
  try {
    read_amass_npz(path);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("0 frames"), std::string::npos) << e.what();
  }
}

// write_amass_npz converts and slices its tensors a chunk at a time while writing; the file must be the one
// written from whole converted copies (the arrays through write_npz), with and without finger poses, from float
// tensors and from non-contiguous ones, for more frames than one chunk holds.
TEST(MotionIo, ChunkedWritingGivesTheBytesOfWholeArrays) {
  for (bool fingers : {true, false}) {
    SCOPED_TRACE(fingers);
    const int64_t F = 700;  // 700 x 156 float64 poses: 874 kB, several chunks
    MotionSequence m;
    m.poses = torch::randn({F, 156}, torch::kFloat);  // float: converted to float64 on writing
    m.trans = torch::randn({3, F}, torch::kDouble).t();  // a transposed view: not contiguous
    m.betas = torch::randn({16}, torch::kFloat);
    m.betas_per_frame = torch::randn({F, 16}, torch::kDouble);  // written as float32
    m.joints = torch::randn({F, 52, 3});
    m.keypoint_error = torch::rand({F});
    m.fps = 59.94;
    m.gender = "female";
    m.has_finger_poses = fingers;
    const auto path = tmp("chunked.npz"), ref = tmp("whole.npz");
    write_amass_npz(path, m);

    Npz npz;
    const at::Tensor poses = m.poses.to(torch::kDouble).contiguous();
    if (fingers) {
      npz["poses"] = tensor_to_npy(poses);
    } else {
      npz["root_orient"] = tensor_to_npy(poses.slice(1, 0, 3).contiguous());
      npz["pose_body"] = tensor_to_npy(poses.slice(1, 3, 66).contiguous());
    }
    npz["trans"] = tensor_to_npy(m.trans.contiguous());
    npz["betas"] = tensor_to_npy(m.betas.to(torch::kDouble));
    npz["mocap_framerate"] = NpyArray::scalar_double(m.fps);
    npz["gender"] = NpyArray::scalar_string(m.gender);
    npz["betas_per_frame"] = tensor_to_npy(m.betas_per_frame.to(torch::kFloat));
    npz["joints"] = tensor_to_npy(m.joints);
    npz["keypoint_error"] = tensor_to_npy(m.keypoint_error);
    write_npz(ref, npz);
    EXPECT_TRUE(read_file(path) == read_file(ref)) << "write_amass_npz differs from the arrays written whole";
    const MotionSequence back = read_amass_npz(path);
    EXPECT_EQ(back.has_finger_poses, fingers);
    EXPECT_TRUE(torch::equal(back.trans, m.trans));
  }
}

// The finiteness checks run a block of frames at a time: a NaN in a late block is still found, and nothing is
// written.
TEST(MotionIo, ANanLateInALongSequenceIsRefusedAndNothingIsWritten) {
  for (const char* bad : {"poses", "trans", "joints"}) {
    SCOPED_TRACE(bad);
    MotionSequence m;
    m.poses = torch::zeros({3000, 156}, torch::kDouble);
    m.trans = torch::zeros({3000, 3}, torch::kDouble);
    m.betas = torch::zeros({16}, torch::kDouble);
    m.joints = torch::zeros({3000, 52, 3});
    at::Tensor t = std::string(bad) == "poses" ? m.poses : std::string(bad) == "trans" ? m.trans : m.joints;
    t.select(0, 2999).view({-1})[1] = std::numeric_limits<double>::infinity();
    const auto path = tmp("nan.npz");
    std::filesystem::remove(path);
    try {
      write_amass_npz(path, m);
      FAIL() << "expected an error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(std::string(bad) + " contains NaN or Inf"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(std::filesystem::exists(path));
  }
}

}  // namespace
}  // namespace skelformer
