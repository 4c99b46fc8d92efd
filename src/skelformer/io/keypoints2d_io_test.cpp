#include "skelformer/io/keypoints2d_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "skelformer/core/check.h"
#include "skelformer/core/npy.h"
#include "skelformer/keypoints/layout.h"

namespace skelformer {
namespace {

namespace fs = std::filesystem;

class Keypoints2DIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("sf_kp2d_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const fs::path& rel, const std::string& text) {
    const fs::path p = dir_ / rel;
    fs::create_directories(p.parent_path());
    std::ofstream(p) << text;
    return p.string();
  }
  // OpenPose person with body K keypoints: keypoint k at (10 k + base, 5 k + base), score s.
  static std::string op_person(int K, double base, double s, int id = -1, bool hands = false) {
    std::string a = "[";
    for (int k = 0; k < K; ++k)
      a += fmt::format("{}{}, {}, {}", k ? ", " : "", 10 * k + base, 5 * k + base, k == 3 ? 0.0 : s);
    a += "]";
    std::string h = "[";
    for (int k = 0; k < 21; ++k) h += fmt::format("{}{}, {}, 0.8", k ? ", " : "", 300 + k, 400 + k);
    h += "]";
    return fmt::format(R"({{"person_id": [{}], "pose_keypoints_2d": {}, "face_keypoints_2d": [], "hand_left_keypoints_2d": {},
      "hand_right_keypoints_2d": []}})", id, a, hands ? h : "[]");
  }
  void openpose_capture(int cams, int frames, int persons_cam0 = 1) {
    for (int c = 0; c < cams; ++c)
      for (int f = 0; f < frames; ++f) {
        std::string people;
        const int np = c == 0 ? persons_cam0 : 1;
        for (int p = 0; p < np; ++p) people += (p ? "," : "") + op_person(25, 100 * c + f + 1000 * p, 0.9, p, true);
        write(fmt::format("pose/cam{:02d}_json/trial_cam{:02d}.{:05d}.json", c + 1, c + 1, f),
              R"({"version": 1.3, "people": [)" + people + "]}");
      }
  }
  fs::path dir_;
};

TEST_F(Keypoints2DIo, OpenPoseFolderOfCameraFolders) {
  openpose_capture(3, 4, 2);
  Keypoints2DReadOptions o;
  o.layout = "body25b";
  o.fps = 60;
  const auto kp = read_keypoints2d({(dir_ / "pose").string()}, o);
  ASSERT_EQ(kp.cameras(), 3);
  EXPECT_EQ(kp.camera_names[0], "cam01_json");
  EXPECT_EQ(kp.camera_names[2], "cam03_json");
  EXPECT_EQ(kp.frames, 4);
  EXPECT_EQ(kp.persons, 2);
  EXPECT_EQ(kp.num_keypoints, 25);
  EXPECT_EQ(kp.layout, "body25b");
  EXPECT_EQ(kp.fps, 60);
  // camera 1 (index), frame 2, keypoint 5: x = 10*5 + 100*1 + 2 (+0.5 pixel convention)
  const float* k = kp.at(1, 2, 0, 5);
  EXPECT_FLOAT_EQ(k[0], 152.5f);
  EXPECT_FLOAT_EQ(k[1], 127.5f);
  EXPECT_FLOAT_EQ(k[2], 0.9f);
  EXPECT_TRUE(std::isnan(kp.at(1, 2, 0, 3)[0]));  // score 0 -> missing, not a zero point
  EXPECT_EQ(kp.at(1, 2, 0, 3)[2], 0.f);
  EXPECT_EQ(kp.person_id(0, 0, 1), 1);
  EXPECT_FALSE(kp.person_present(1, 0, 1));  // camera 2 has one person: slot 1 absent
  EXPECT_TRUE(kp.person_present(0, 0, 1));
}

TEST_F(Keypoints2DIo, OpenPoseHandsIntoWholebody) {
  openpose_capture(2, 1);
  Keypoints2DReadOptions o;
  o.layout = "body25";
  o.output_layout = "wholebody65";
  const auto kp = read_keypoints2d({(dir_ / "pose/cam01_json").string(), (dir_ / "pose/cam02_json").string()}, o);
  const auto& w = get_layout("wholebody65");
  EXPECT_EQ(kp.num_keypoints, 65);
  // body25 index of left_shoulder is 5: x = 50 + 0 + 0.5
  EXPECT_FLOAT_EQ(kp.at(0, 0, 0, w.index("left_shoulder"))[0], 50.5f);
  EXPECT_FLOAT_EQ(kp.at(0, 0, 0, w.index("left_index1"))[0], 305.5f);
  EXPECT_EQ(kp.at(0, 0, 0, w.index("right_index1"))[2], 0.f);  // empty right hand array: missing
  EXPECT_EQ(kp.at(0, 0, 0, w.index("left_heel"))[2], 0.9f);
}

TEST_F(Keypoints2DIo, MismatchedFrameCountsArePaddedOrRefused) {
  openpose_capture(2, 3);
  fs::remove(dir_ / "pose/cam02_json/trial_cam02.00002.json");
  Keypoints2DReadOptions o;
  o.layout = "body25b";
  const auto kp = read_keypoints2d({(dir_ / "pose").string()}, o);
  EXPECT_EQ(kp.frames, 3);
  EXPECT_FALSE(kp.person_present(1, 2, 0));
  EXPECT_TRUE(kp.person_present(0, 2, 0));
  o.strict_frames = true;
  try {
    read_keypoints2d({(dir_ / "pose").string()}, o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cam02_json"), std::string::npos) << e.what();
  }
}

TEST_F(Keypoints2DIo, TruncatedJsonIsAnErrorOrASkippedFrame) {
  openpose_capture(2, 3);
  const std::string bad = write("pose/cam01_json/trial_cam01.00001.json", R"({"version": 1.3, "people": [{"pose_keyp)");
  Keypoints2DReadOptions o;
  o.layout = "body25b";
  try {
    read_keypoints2d({(dir_ / "pose").string()}, o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("trial_cam01.00001.json"), std::string::npos) << e.what();
  }
  o.skip_bad_files = true;
  const auto kp = read_keypoints2d({(dir_ / "pose").string()}, o);
  EXPECT_FALSE(kp.person_present(0, 1, 0));
  EXPECT_TRUE(kp.person_present(0, 2, 0));
}

TEST_F(Keypoints2DIo, WrongKeypointCountMissingFolderUnknownLayout) {
  openpose_capture(1, 1);
  Keypoints2DReadOptions o;
  o.layout = "coco17";  // files hold 25 keypoints
  EXPECT_THROW(read_keypoints2d({(dir_ / "pose").string()}, o), Error);
  o.layout = "body25b";
  try {
    read_keypoints2d({(dir_ / "pose/cam01_json").string(), (dir_ / "pose/cam07_json").string()}, o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cam07_json"), std::string::npos) << e.what();
  }
  o.layout = "body99";
  try {
    read_keypoints2d({(dir_ / "pose").string()}, o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("body99"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("body25b"), std::string::npos);
  }
  o.layout = "";
  EXPECT_THROW(read_keypoints2d({(dir_ / "pose").string()}, o), Error);
}

TEST_F(Keypoints2DIo, AStringValueOrAnEmptyCameraFolderIsAnError) {
  openpose_capture(2, 1);
  Keypoints2DReadOptions o;
  o.layout = "body25b";
  std::string person = op_person(25, 0, 0.9);
  person.replace(person.find("[0, 0, 0.9") + 1, 1, "\"abc\"");
  const std::string bad = write("pose/cam02_json/trial_cam02.00000.json", R"({"people": [)" + person + "]}");
  try {
    read_keypoints2d({(dir_ / "pose").string()}, o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("pose_keypoints_2d"), std::string::npos) << e.what();
  }
  person = op_person(25, 0, 0.9);
  person.replace(person.find("[0, 0, 0.9") + 1, 1, "null");  // null stays a missing value
  write("pose/cam02_json/trial_cam02.00000.json", R"({"people": [)" + person + "]}");
  EXPECT_EQ(read_keypoints2d({(dir_ / "pose").string()}, o).cameras(), 2);
  fs::create_directories(dir_ / "pose/cam03_json");
  try {
    read_keypoints2d({(dir_ / "pose").string()}, o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find((dir_ / "pose/cam03_json").string()), std::string::npos) << e.what();
  }
}

TEST_F(Keypoints2DIo, MmposePredictionsAndCocoResults) {
  std::string inst;
  auto instance = [](double base, double s) {
    std::string k = "[", sc = "[";
    for (int i = 0; i < 17; ++i) {
      k += fmt::format("{}[{}, {}]", i ? ", " : "", base + i, base + 2 * i);
      sc += fmt::format("{}{}", i ? ", " : "", i == 0 ? 1.7 : s);  // heatmap scores can exceed 1
    }
    return fmt::format(R"({{"keypoints": {}], "keypoint_scores": {}], "bbox": [[0, 0, 1, 1]], "track_id": 4}})", k, sc);
  };
  const std::string mm = write("mm_cam1.json", fmt::format(R"([{{"frame_id": 0, "instances": [{}]}},
      {{"frame_id": 1, "instances": [{}, {}]}}])", instance(10, 0.8), instance(20, 0.7), instance(500, 0.6)));
  std::string coco = "[";
  for (int img : {7, 3}) {
    std::string k;
    for (int i = 0; i < 17; ++i) k += fmt::format("{}{}, {}, 0.5", i ? ", " : "", img * 100 + i, img);
    coco += fmt::format(R"({}{{"image_id": {}, "category_id": 1, "keypoints": [{}], "score": 0.9}})", img == 7 ? "" : ",", img, k);
  }
  const std::string cc = write("coco_cam2.json", coco + "]");
  Keypoints2DReadOptions o;
  o.layout = "coco17";
  const auto kp = read_keypoints2d({mm, cc}, o);
  EXPECT_EQ(kp.camera_names[0], "mm_cam1");
  EXPECT_EQ(kp.frames, 2);
  EXPECT_EQ(kp.persons, 2);
  EXPECT_FLOAT_EQ(kp.at(0, 1, 1, 2)[0], 502.5f);
  EXPECT_FLOAT_EQ(kp.at(0, 0, 0, 0)[2], 1.0f);  // clamped
  EXPECT_EQ(kp.person_id(0, 0, 0), 4);
  // COCO results sorted by image_id: frame 0 = image 3.
  EXPECT_FLOAT_EQ(kp.at(1, 0, 0, 1)[0], 301.5f);
  EXPECT_FLOAT_EQ(kp.at(1, 1, 0, 1)[0], 701.5f);
}

TEST_F(Keypoints2DIo, MediaPipeCsvAndJson) {
  const auto& b = get_layout("blazepose33");
  std::string header = "frame", row0 = "0", row1 = "1";
  for (int k = 0; k < 33; ++k) {
    header += fmt::format(",{}_x,{}_y,{}_visibility", b.names[k], b.names[k], b.names[k]);
    row0 += fmt::format(",{},{},0.9", 0.01 * k, 0.02 * k);
    row1 += k == 5 ? ",nan,nan,0.9" : fmt::format(",{},{},0.8", 0.01 * k, 0.02 * k);
  }
  const std::string csv = write("mp_cam1.csv", header + "\n" + row0 + "\n" + row1 + "\n");
  std::string lm = "[";
  for (int k = 0; k < 33; ++k) lm += fmt::format(R"({}{{"x": {}, "y": 0.5, "z": 0.1, "visibility": 0.7}})", k ? "," : "", 0.01 * k);
  lm += "]";
  const std::string js = write("mp_cam2.json", fmt::format(R"([{{"frame": 0, "landmarks": {}}}, {{"frame": 1, "landmarks": [{}]}}])", lm, lm));
  Keypoints2DReadOptions o;
  o.layout = "blazepose33";
  EXPECT_THROW(read_keypoints2d({csv, js}, o), Error);  // normalised coordinates need the image size
  o.image_width = 1000;
  o.image_height = 500;
  const auto kp = read_keypoints2d({csv, js}, o);
  EXPECT_EQ(kp.frames, 2);
  EXPECT_FLOAT_EQ(kp.at(0, 0, 0, 10)[0], 100.f);
  EXPECT_FLOAT_EQ(kp.at(0, 0, 0, 10)[1], 100.f);
  EXPECT_EQ(kp.at(0, 1, 0, 5)[2], 0.f);  // NaN -> missing
  EXPECT_FLOAT_EQ(kp.at(1, 1, 0, 3)[0], 30.f);
  EXPECT_FLOAT_EQ(kp.at(1, 1, 0, 3)[1], 250.f);
  // Truncated CSV row.
  const std::string bad = write("mp_bad.csv", header + "\n" + row0.substr(0, 40) + "\n");
  try {
    read_keypoints2d({bad}, o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("mp_bad.csv"), std::string::npos);
  }
}

TEST_F(Keypoints2DIo, NpzRoundTripAndLayoutConversion) {
  MultiViewKeypoints2D kp;
  kp.resize(2, 3, 1, 17);
  kp.layout = "coco17";
  kp.fps = 30;
  kp.camera_names = {"a", "b"};
  float* d = kp.at(1, 2, 0, 16);
  d[0] = 1;
  d[1] = 2;
  d[2] = 0.5f;
  const std::string p = (dir_ / "kp.npz").string();
  write_keypoints2d_npz(p, kp);
  Keypoints2DReadOptions o;
  o.layout = "coco17";
  auto back = read_keypoints2d({p}, o);
  EXPECT_EQ(back.camera_names, kp.camera_names);
  EXPECT_EQ(back.fps, 30);
  EXPECT_FLOAT_EQ(back.at(1, 2, 0, 16)[1], 2.f);
  EXPECT_TRUE(std::isnan(back.at(0, 0, 0, 0)[0]));
  o.output_layout = "h36m17";
  back = read_keypoints2d({p}, o);
  const auto& h = get_layout("h36m17");
  EXPECT_FLOAT_EQ(back.at(1, 2, 0, h.index("right_ankle"))[0], 1.f);
  EXPECT_EQ(back.at(1, 2, 0, h.index("pelvis"))[2], 0.f);  // coco17 has no pelvis: missing
}

// A float64 file with more values than the reader converts at a time: the scores and coordinates are judged as
// doubles (a tiny positive score keeps its point, a coordinate beyond float's range is missing), on both sides
// of a chunk boundary, exactly as a reader converting the whole array to double first would.
TEST_F(Keypoints2DIo, Float64NpzIsNarrowedAsDoublesAcrossChunks) {
  const int64_t C = 4, F = 70, P = 1, K = 17, n = C * F * P * K;  // 4,760 keypoints, 14,280 values
  std::vector<double> v(static_cast<size_t>(3 * n));
  for (int64_t j = 0; j < n; ++j) {
    v[3 * j] = double(j) + 0.1;
    v[3 * j + 1] = -double(j) / 3;
    v[3 * j + 2] = 0.5;
  }
  auto plant = [&](int64_t j, double x, double y, double s) { v[3 * j] = x, v[3 * j + 1] = y, v[3 * j + 2] = s; };
  plant(4095, 1.5, 2.5, 1e-50);  // the last keypoint of the first 4,096
  plant(4096, 1e300, 1, 0.9);
  plant(4097, 3, 4, 7.0);
  plant(n - 1, 0.1, 0.2, std::nan(""));
  std::vector<int64_t> ids(static_cast<size_t>(C * F * P), 2);
  const std::string p = (dir_ / "f64.npz").string();
  {
    NpzWriter w(p);
    w.add_view("keypoints2d", v, {C, F, P, K, 3});
    w.add_view("person_ids", ids, {C, F, P});
    w.add("camera_names", NpyArray::from_strings({"a", "b", "c", "d"}));
    w.add("layout", NpyArray::scalar_string("coco17"));
    w.add("fps", NpyArray::scalar_double(25));
    w.commit();
  }
  Keypoints2DReadOptions o;
  o.layout = "coco17";
  const MultiViewKeypoints2D kp = read_keypoints2d({p}, o);
  ASSERT_EQ(kp.data.size(), v.size());
  EXPECT_EQ(kp.fps, 25);
  EXPECT_EQ(kp.person_ids.front(), 2);
  for (int64_t j = 0; j < n; ++j) {
    SCOPED_TRACE(j);
    const float* d = kp.data.data() + 3 * j;
    if (j == 4095) {  // positive as a double: kept, its score underflows to 0
      EXPECT_EQ(d[0], 1.5f);
      EXPECT_EQ(d[1], 2.5f);
      EXPECT_EQ(d[2], 0.f);
    } else if (j == 4096 || j == n - 1) {  // beyond float's range, or no score: missing
      EXPECT_TRUE(std::isnan(d[0]) && std::isnan(d[1]));
      EXPECT_EQ(d[2], 0.f);
    } else if (j == 4097) {  // scores above 1 are 1
      EXPECT_EQ(d[0], 3.f);
      EXPECT_EQ(d[2], 1.f);
    } else {
      ASSERT_EQ(d[0], static_cast<float>(v[3 * j]));
      ASSERT_EQ(d[1], static_cast<float>(v[3 * j + 1]));
      ASSERT_EQ(d[2], 0.5f);
    }
  }
  // The file's bytes as written: the writer stored the doubles themselves.
  const NpyArray raw = read_npz(p).at("keypoints2d");
  ASSERT_EQ(raw.bytes.size(), 8 * v.size());
  EXPECT_EQ(std::memcmp(raw.bytes.data(), v.data(), raw.bytes.size()), 0);
}


// Every frame of open_keypoints2d's blocks, `block` frames at a time, as one MultiViewKeypoints2D.
MultiViewKeypoints2D read_blocks(const std::vector<std::string>& sources, const Keypoints2DReadOptions& o,
                                 int64_t block) {
  const auto in = open_keypoints2d(sources, o);
  EXPECT_TRUE(in->header().data.empty());
  return read_all_blocks(*in, block);
}

void expect_same_keypoints(const MultiViewKeypoints2D& a, const MultiViewKeypoints2D& b) {
  EXPECT_EQ(a.layout, b.layout);
  EXPECT_EQ(a.fps, b.fps);
  EXPECT_EQ(a.camera_names, b.camera_names);
  EXPECT_EQ(a.frames, b.frames);
  EXPECT_EQ(a.persons, b.persons);
  EXPECT_EQ(a.num_keypoints, b.num_keypoints);
  ASSERT_EQ(a.data.size(), b.data.size());
  EXPECT_EQ(std::memcmp(a.data.data(), b.data.data(), 4 * a.data.size()), 0);  // NaN coordinates alike
  EXPECT_EQ(a.person_ids, b.person_ids);
}

// The npz streamed a block of frames at a time gives what the whole read gives: values judged as doubles, person
// ids, a layout conversion, the fps option; the other sources come from memory the same way.
TEST_F(Keypoints2DIo, BlocksOfAnNpzGiveTheWholeRead) {
  const int64_t C = 3, F = 50, P = 2, K = 17;
  std::vector<double> v(static_cast<size_t>(C * F * P * K * 3));
  std::vector<int64_t> ids(static_cast<size_t>(C * F * P));
  for (size_t j = 0; j < v.size(); j += 3) {
    v[j] = double(j % 977) + 0.25;
    v[j + 1] = double(j % 311) * 0.5;
    v[j + 2] = j % 7 == 0 ? 0.0 : j % 11 == 0 ? 3.0 : 0.05 * double(j % 19);  // missing, clamped, kept
  }
  v[3 * 100] = 1e300;                      // beyond float's range: missing
  v[v.size() - 1] = std::nan("");          // the very last score
  for (size_t i = 0; i < ids.size(); ++i) ids[i] = int64_t(i % 5) - 1;
  const std::string p = (dir_ / "blocks.npz").string();
  {
    NpzWriter w(p);
    w.add_view("keypoints2d", v, {C, F, P, K, 3});
    w.add_view("person_ids", ids, {C, F, P});
    w.add("camera_names", NpyArray::from_strings({"a", "b", "c"}));
    w.add("layout", NpyArray::scalar_string("coco17"));
    w.add("fps", NpyArray::scalar_double(25));
    w.commit();
  }
  Keypoints2DReadOptions o;
  o.layout = "coco17";
  for (const std::string out : {"", "h36m17"})
    for (double fps : {0.0, 60.0})
      for (int64_t block : {1, 9, 1000}) {
        SCOPED_TRACE(fmt::format("output layout '{}' fps {} block {}", out, fps, block));
        o.output_layout = out;
        o.fps = fps;
        expect_same_keypoints(read_keypoints2d({p}, o), read_blocks({p}, o, block));
      }
  // Without person ids.
  {
    NpzWriter w(p);
    w.add_view("keypoints2d", v, {C, F, P, K, 3});
    w.add("camera_names", NpyArray::from_strings({"a", "b", "c"}));
    w.add("layout", NpyArray::scalar_string("coco17"));
    w.commit();
  }
  o = {};
  o.layout = "coco17";
  expect_same_keypoints(read_keypoints2d({p}, o), read_blocks({p}, o, 16));
  // OpenPose folders: read whole, handed out in blocks.
  openpose_capture(2, 5, 2);
  o.layout = "body25";
  expect_same_keypoints(read_keypoints2d({(dir_ / "pose").string()}, o), read_blocks({(dir_ / "pose").string()}, o, 2));
}

// A corrupt member is refused by the streaming reader too, naming the file: a changed byte late in the deflated
// keypoints makes zlib's error or the CRC, which finish() checks after the last block.
TEST_F(Keypoints2DIo, BlocksOfACorruptNpzAreRefused) {
  MultiViewKeypoints2D kp;
  kp.resize(4, 400, 1, 17);
  kp.layout = "coco17";
  kp.camera_names = {"a", "b", "c", "d"};
  for (size_t i = 0; i < kp.data.size(); i += 3) {
    kp.data[i] = float(i % 1013);
    kp.data[i + 1] = float(i % 769);
    kp.data[i + 2] = 0.8f;
  }
  const std::string p = (dir_ / "bad.npz").string();
  write_keypoints2d_npz(p, kp);
  std::string z;
  {
    std::ifstream in(p, std::ios::binary);
    z.assign(std::istreambuf_iterator<char>(in), {});
  }
  const size_t central = z.rfind("keypoints2d.npy") - 46;
  uint32_t csize, loff;
  std::memcpy(&csize, z.data() + central + 20, 4);
  std::memcpy(&loff, z.data() + central + 42, 4);
  z[loff + 30 + 15 + csize - 300] ^= 0x5a;
  std::ofstream(p, std::ios::binary) << z;
  Keypoints2DReadOptions o;
  o.layout = "coco17";
  try {
    read_blocks({p}, o, 64);
    ADD_FAILURE() << "a corrupt npz was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(p + ":keypoints2d.npy"), std::string::npos) << e.what();
  }
  // A file without the keypoints: read_keypoints2d's error, naming the missing array.
  {
    NpzWriter w(p);
    w.add("layout", NpyArray::scalar_string("coco17"));
    w.commit();
  }
  try {
    open_keypoints2d({p}, o);
    ADD_FAILURE() << "an npz without keypoints2d was opened";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing array 'keypoints2d'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace skelformer
