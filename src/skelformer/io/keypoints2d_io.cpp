#include "skelformer/io/keypoints2d_io.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <sstream>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/log.h"
#include "skelformer/core/npy.h"
#include "skelformer/keypoints/layout.h"

namespace skelformer {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();
constexpr float kPixelShift = 0.5f;  // OpenCV centre convention -> project corner convention

struct Person {
  int32_t id = -1;
  std::vector<float> kps;  // [K_src, 3]
};
using Frame = std::vector<Person>;

struct View {
  std::string name;
  std::vector<int64_t> numbers;  // frame number of each entry of `frames`
  std::vector<Frame> frames;
  std::vector<std::string> names;  // source keypoint names
  bool pixel_centre = true;        // coordinates in OpenCV's centre convention
  bool normalised = false;         // coordinates in [0, 1] (MediaPipe)
};

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// The last run of digits in a file name (without extension), -1 when none.
int64_t last_number(const std::string& stem) {
  int end = static_cast<int>(stem.size()) - 1;
  while (end >= 0 && !std::isdigit(static_cast<unsigned char>(stem[end]))) --end;
  if (end < 0) return -1;
  int b = end;
  while (b > 0 && std::isdigit(static_cast<unsigned char>(stem[b - 1]))) --b;
  return std::stoll(stem.substr(b, end - b + 1));
}

void set_kp(float* d, double x, double y, double s) {
  if (!(s > 0) || !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(s)) {
    d[0] = d[1] = kNaNf;
    d[2] = 0.f;
    return;
  }
  d[0] = static_cast<float>(x);
  d[1] = static_cast<float>(y);
  d[2] = static_cast<float>(std::min(1.0, s));
  if (!std::isfinite(d[0]) || !std::isfinite(d[1])) {  // finite as double, beyond float's range: missing too
    d[0] = d[1] = kNaNf;
    d[2] = 0.f;
  }
}

// A number, or NaN for null (a missing value); anything else (a string, an array ...) is an error naming the file
// and the field: it is a broken file, not a missing point.
double num_or_nan(const json& v, const std::string& where, const std::string& field, size_t index) {
  if (v.is_number()) return v.get<double>();
  SF_THROW_IF(!v.is_null(), "{}: '{}'[{}] is {} {}, expected a number (or null for a missing value)", where, field,
              index, v.type_name(), v.dump().substr(0, 40));
  return std::numeric_limits<double>::quiet_NaN();
}

json parse_json_file(const std::string& path) {
  try {
    return json::parse(read_file(path));
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number that overflows
    SF_THROW("{}: malformed or truncated JSON: {}", path, e.what());
  }
}

// Flat [x, y, s, x, y, s, ...] array of `k` keypoints into dst.
void flat_triplets(const json& a, size_t k, float* dst, const std::string& where, const std::string& field) {
  SF_THROW_IF(!a.is_array(), "{}: '{}' must be an array", where, field);
  SF_THROW_IF(a.size() != 3 * k, "{}: '{}' holds {} values, expected {} ({} keypoints x 3) for the layout", where, field,
              a.size(), 3 * k, k);
  for (size_t i = 0; i < k; ++i)
    set_kp(dst + 3 * i, num_or_nan(a[3 * i], where, field, 3 * i), num_or_nan(a[3 * i + 1], where, field, 3 * i + 1),
           num_or_nan(a[3 * i + 2], where, field, 3 * i + 2));
}

int32_t person_id_of(const json& p) {
  for (const char* key : {"person_id", "track_id", "id"}) {
    if (!p.contains(key)) continue;
    const json& v = p[key];
    if (v.is_number_integer()) return v.get<int32_t>();
    if (v.is_array() && !v.empty() && v[0].is_number_integer()) return v[0].get<int32_t>();
  }
  return -1;
}

// ---- OpenPose ----------------------------------------------------------------------------------------------

Frame read_openpose_frame(const std::string& path, const std::vector<std::string>& body_names, bool hands) {
  const json j = parse_json_file(path);
  SF_THROW_IF(!j.is_object() || !j.contains("people") || !j["people"].is_array(),
              "{}: not an OpenPose file (expected an object with a 'people' array)", path);
  Frame frame;
  const size_t kb = body_names.size(), K = kb + (hands ? 42 : 0);
  for (size_t i = 0; i < j["people"].size(); ++i) {
    const json& p = j["people"][i];
    const std::string where = fmt::format("{}: people[{}]", path, i);
    Person person;
    person.id = person_id_of(p);
    person.kps.assign(3 * K, 0.f);
    for (size_t k = 0; k < K; ++k) person.kps[3 * k] = person.kps[3 * k + 1] = kNaNf;
    SF_THROW_IF(!p.contains("pose_keypoints_2d"), "{}: missing 'pose_keypoints_2d'", where);
    if (!p["pose_keypoints_2d"].empty()) flat_triplets(p["pose_keypoints_2d"], kb, person.kps.data(), where, "pose_keypoints_2d");
    if (hands) {
      const char* fields[2] = {"hand_left_keypoints_2d", "hand_right_keypoints_2d"};
      for (int h = 0; h < 2; ++h)
        if (p.contains(fields[h]) && p[fields[h]].is_array() && !p[fields[h]].empty())
          flat_triplets(p[fields[h]], 21, person.kps.data() + 3 * (kb + 21 * h), where, fields[h]);
    }
    frame.push_back(std::move(person));
  }
  return frame;
}

View read_openpose_folder(const std::string& dir, const std::vector<std::string>& body_names, bool hands,
                          const Keypoints2DReadOptions& opt) {
  View v;
  v.name = fs::path(dir).filename().string();
  if (v.name.empty()) v.name = fs::path(dir).parent_path().filename().string();
  v.names = body_names;
  if (hands) {
    for (const char* side : {"left", "right"})
      for (const auto& n : sided_hand_layout(side).names) v.names.push_back(n);
  }
  std::vector<std::pair<int64_t, std::string>> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && lower(e.path().extension().string()) == ".json")
      files.emplace_back(last_number(e.path().stem().string()), e.path().string());
  SF_THROW_IF(files.empty(), "{}: no .json files (expected one OpenPose file per frame)", dir);
  std::sort(files.begin(), files.end());
  for (size_t i = 0; i < files.size(); ++i) {
    SF_THROW_IF(files[i].first < 0, "{}: file name has no frame number", files[i].second);
    SF_THROW_IF(i > 0 && files[i].first == files[i - 1].first, "{} and {}: the same frame number {}", files[i - 1].second,
                files[i].second, files[i].first);
    Frame fr;
    try {
      fr = read_openpose_frame(files[i].second, body_names, hands);
    } catch (const Error& e) {
      if (!opt.skip_bad_files) throw;
      log_warn(fmt::format("skipping a bad frame file (empty frame): {}", e.what()));
    }
    v.numbers.push_back(files[i].first);
    v.frames.push_back(std::move(fr));
  }
  return v;
}

// ---- MMPose / COCO / MediaPipe JSON -----------------------------------------------------------------------

Person mmpose_instance(const json& inst, size_t K, const std::string& where) {
  Person p;
  p.id = person_id_of(inst);
  p.kps.assign(3 * K, 0.f);
  SF_THROW_IF(!inst.contains("keypoints") || !inst["keypoints"].is_array(), "{}: missing 'keypoints'", where);
  const json& kps = inst["keypoints"];
  SF_THROW_IF(kps.size() != K, "{}: 'keypoints' holds {} keypoints, the layout has {}", where, kps.size(), K);
  const json* scores = inst.contains("keypoint_scores") ? &inst["keypoint_scores"] : nullptr;
  SF_THROW_IF(scores && (!scores->is_array() || scores->size() != K), "{}: 'keypoint_scores' must hold {} numbers", where, K);
  for (size_t k = 0; k < K; ++k) {
    const json& xy = kps[k];
    SF_THROW_IF(!xy.is_array() || xy.size() < 2, "{}: keypoints[{}] must be [x, y]", where, k);
    const double s = scores ? num_or_nan((*scores)[k], where, "keypoint_scores", k)
                            : (xy.size() > 2 ? num_or_nan(xy[2], where, "keypoints", k) : 1.0);
    set_kp(p.kps.data() + 3 * k, num_or_nan(xy[0], where, "keypoints", k), num_or_nan(xy[1], where, "keypoints", k), s);
  }
  return p;
}

Person mediapipe_person(const json& lms, size_t K, const std::string& where) {
  Person p;
  p.kps.assign(3 * K, 0.f);
  SF_THROW_IF(!lms.is_array() || lms.size() != K, "{}: landmarks must hold {} entries for the layout, got {}", where, K,
              lms.is_array() ? lms.size() : 0);
  for (size_t k = 0; k < K; ++k) {
    const json& l = lms[k];
    SF_THROW_IF(!l.is_object(), "{}: landmark {} must be an object with x, y", where, k);
    double s = 1.0;
    auto value = [&](const char* key) { return num_or_nan(l[key], where, "landmarks", k); };
    if (l.contains("visibility")) s = value("visibility");
    else if (l.contains("score")) s = value("score");
    set_kp(p.kps.data() + 3 * k, l.contains("x") ? value("x") : NAN, l.contains("y") ? value("y") : NAN, s);
  }
  return p;
}

View read_json_file(const std::string& path, const std::vector<std::string>& names) {
  const json j = parse_json_file(path);
  View v;
  v.name = fs::path(path).stem().string();
  v.names = names;
  const size_t K = names.size();
  const json* list = &j;
  if (j.is_object() && j.contains("instance_info")) list = &j["instance_info"];
  SF_THROW_IF(!list->is_array(), "{}: expected a list of frames (MMPose), of results (COCO) or of landmarks (MediaPipe)", path);
  if (list->empty()) return v;
  const json& first = (*list)[0];
  SF_THROW_IF(!first.is_object(), "{}: entries must be objects", path);
  if (first.contains("instances")) {  // MMPose / RTMPose predictions
    for (size_t i = 0; i < list->size(); ++i) {
      const json& fr = (*list)[i];
      const std::string where = fmt::format("{}: frame entry {}", path, i);
      SF_THROW_IF(!fr.is_object() || !fr.contains("instances") || !fr["instances"].is_array(), "{}: missing 'instances'", where);
      Frame frame;
      for (size_t p = 0; p < fr["instances"].size(); ++p)
        frame.push_back(mmpose_instance(fr["instances"][p], K, fmt::format("{} instance {}", where, p)));
      v.numbers.push_back(fr.contains("frame_id") && fr["frame_id"].is_number_integer() ? fr["frame_id"].get<int64_t>()
                                                                                          : static_cast<int64_t>(i));
      v.frames.push_back(std::move(frame));
    }
  } else if (first.contains("landmarks")) {  // MediaPipe-style
    v.pixel_centre = false;
    for (size_t i = 0; i < list->size(); ++i) {
      const json& fr = (*list)[i];
      const std::string where = fmt::format("{}: frame entry {}", path, i);
      SF_THROW_IF(!fr.is_object() || !fr.contains("landmarks") || !fr["landmarks"].is_array(), "{}: missing 'landmarks'", where);
      const json& lm = fr["landmarks"];
      Frame frame;
      if (!lm.empty() && lm[0].is_array())
        for (size_t p = 0; p < lm.size(); ++p) frame.push_back(mediapipe_person(lm[p], K, fmt::format("{} person {}", where, p)));
      else if (!lm.empty())
        frame.push_back(mediapipe_person(lm, K, where));
      v.numbers.push_back(fr.contains("frame") && fr["frame"].is_number_integer() ? fr["frame"].get<int64_t>()
                                                                                   : static_cast<int64_t>(i));
      v.frames.push_back(std::move(frame));
    }
  } else if (first.contains("keypoints")) {  // COCO result list, grouped by image_id
    std::map<int64_t, Frame> by_image;
    for (size_t i = 0; i < list->size(); ++i) {
      const json& r = (*list)[i];
      const std::string where = fmt::format("{}: result {}", path, i);
      SF_THROW_IF(!r.is_object() || !r.contains("keypoints"), "{}: missing 'keypoints'", where);
      const int64_t img = r.contains("image_id") && r["image_id"].is_number_integer() ? r["image_id"].get<int64_t>() : 0;
      Person p;
      p.id = person_id_of(r);
      p.kps.assign(3 * K, 0.f);
      flat_triplets(r["keypoints"], K, p.kps.data(), where, "keypoints");
      by_image[img].push_back(std::move(p));
    }
    int64_t idx = 0;
    for (auto& [img, frame] : by_image) {
      v.numbers.push_back(idx++);
      v.frames.push_back(std::move(frame));
    }
  } else {
    SF_THROW("{}: unrecognised JSON keypoints (entries need 'instances', 'keypoints' or 'landmarks')", path);
  }
  return v;
}

// ---- MediaPipe-style CSV -------------------------------------------------------------------------------------

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char ch : line) {
    if (ch == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (ch != '\r') {
      cur += ch;
    }
  }
  out.push_back(cur);
  for (auto& s : out) {
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.erase(s.begin());
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  }
  return out;
}

View read_csv_file(const std::string& path, const std::vector<std::string>& names) {
  std::istringstream in(read_file(path));
  View v;
  v.name = fs::path(path).stem().string();
  v.names = names;
  v.pixel_centre = false;
  std::string line;
  SF_THROW_IF(!std::getline(in, line), "{}: empty CSV (expected a header row)", path);
  const auto header = split_csv(line);
  std::map<std::string, int> col;
  for (size_t i = 0; i < header.size(); ++i) col[lower(header[i])] = static_cast<int>(i);
  const size_t K = names.size();
  std::vector<std::array<int, 3>> cols(K);
  for (size_t k = 0; k < K; ++k) {
    auto find = [&](std::initializer_list<std::string> keys) {
      for (const auto& key : keys)
        if (auto it = col.find(key); it != col.end()) return it->second;
      return -1;
    };
    const std::string n = names[k], i = std::to_string(k);
    cols[k] = {find({n + "_x", "x" + i, "x_" + i}), find({n + "_y", "y" + i, "y_" + i}),
               find({n + "_visibility", n + "_score", "visibility" + i, "score" + i, "visibility_" + i, "score_" + i})};
    SF_THROW_IF(cols[k][0] < 0 || cols[k][1] < 0, "{}: no columns for keypoint {} '{}' (expected {}_x/{}_y or x{}/y{})",
                path, k, n, n, n, i, i);
  }
  const int frame_col = col.count("frame") ? col["frame"] : -1, person_col = col.count("person") ? col["person"] : -1;
  std::map<int64_t, Frame> frames;
  int64_t row = 0;
  auto parse = [&](const std::string& s, const char* what) -> double {
    if (s.empty() || lower(s) == "nan") return std::numeric_limits<double>::quiet_NaN();
    try {
      size_t used = 0;
      const double d = std::stod(s, &used);
      SF_THROW_IF(used != s.size(), "{}: row {}: {} '{}' is not a number", path, row + 2, what, s);
      return d;
    } catch (const std::logic_error&) {
      SF_THROW("{}: row {}: {} '{}' is not a number", path, row + 2, what, s);
    }
  };
  while (std::getline(in, line)) {
    if (line.empty() || line == "\r") continue;
    const auto f = split_csv(line);
    SF_THROW_IF(f.size() != header.size(), "{}: row {} has {} fields, the header has {} (truncated file?)", path, row + 2,
                f.size(), header.size());
    // Frame and person columns are integers; a value outside the range (or NaN) is an error, not a cast.
    auto index = [&](const std::string& cell, const char* what, double lo, double hi) {
      const double v = parse(cell, what);
      SF_THROW_IF(!(v >= lo && v <= hi) || v != std::floor(v), "{}: row {}: {} '{}' is not an integer in [{}, {}]", path,
                  row + 2, what, cell, lo, hi);
      return static_cast<int64_t>(v);
    };
    const int64_t fr = frame_col >= 0 ? index(f[frame_col], "frame", 0, 1e12) : row;
    Person p;
    p.id = person_col >= 0 ? static_cast<int32_t>(index(f[person_col], "person", -1, 2147483647.0)) : -1;
    p.kps.assign(3 * K, 0.f);
    for (size_t k = 0; k < K; ++k)
      set_kp(p.kps.data() + 3 * k, parse(f[cols[k][0]], "x"), parse(f[cols[k][1]], "y"),
             cols[k][2] >= 0 ? parse(f[cols[k][2]], "score") : 1.0);
    frames[fr].push_back(std::move(p));
    ++row;
  }
  for (auto& [n, fr] : frames) {
    v.numbers.push_back(n);
    v.frames.push_back(std::move(fr));
  }
  return v;
}

// ---- npz ----------------------------------------------------------------------------------------------------

// The shape of `keypoints2d` [C, F, P, K, 3], checked.
void check_npz_shape(const std::string& path, const NpyArray& a) {
  SF_THROW_IF(a.shape.size() != 5 || a.shape[4] != 3 || !a.is_numeric(), "{}: 'keypoints2d' has shape {}, expected [C, F, P, K, 3]",
              path, a.shape_str());
}

// The camera names, layout and fps of the npz (its small members, in `npz`) into `kp`, whose size is set.
void read_npz_header(const std::string& path, const Npz& npz, MultiViewKeypoints2D& kp) {
  const int64_t cameras = kp.cameras();
  const NpyArray& names = npz_get(npz, "camera_names", path, "[C] strings");
  kp.camera_names = names.to_strings();
  SF_THROW_IF(static_cast<int64_t>(kp.camera_names.size()) != cameras, "{}: 'camera_names' has {} names for {} cameras",
              path, kp.camera_names.size(), cameras);
  kp.layout = npz_get(npz, "layout", path, "string").to_strings().at(0);
  if (auto it = npz.find("fps"); it != npz.end()) kp.fps = it->second.to_doubles().at(0);
}

// Keypoints (x, y, score) as the file holds them, n values, into kp data at `out` (set_kp judges each as doubles
// before narrowing).
void set_kps(float* out, const double* vals, int64_t n) {
  for (int64_t i = 0; i < n; i += 3) set_kp(out + i, vals[i], vals[i + 1], vals[i + 2]);
}

MultiViewKeypoints2D read_npz_source(const std::string& path) {
  Npz npz = read_npz(path);
  const NpyArray& a = npz_get(npz, "keypoints2d", path, "[C, F, P, K, 3]");
  check_npz_shape(path, a);
  MultiViewKeypoints2D kp;
  kp.resize(a.shape[0], a.shape[1], a.shape[2], a.shape[3]);
  {
    // Converted as doubles a chunk at a time: no float64 copy of the whole array (docs/memory.md).
    const int64_t n = a.numel(), chunk = 3 * 4096;
    std::vector<double> vals(static_cast<size_t>(std::min(n, chunk)));
    for (int64_t first = 0; first < n; first += chunk) {
      const int64_t m = std::min(chunk, n - first);
      a.copy_to(vals.data(), first, m);
      set_kps(kp.data.data() + first, vals.data(), m);
    }
  }
  // The file's copy is freed before the smaller arrays are converted (the key stays for the errors' lists).
  std::vector<uint8_t>().swap(npz.at("keypoints2d").bytes);
  read_npz_header(path, npz, kp);
  if (auto it = npz.find("person_ids"); it != npz.end()) {
    const auto ids = it->second.to_ints();
    SF_THROW_IF(ids.size() != kp.person_ids.size(), "{}: 'person_ids' must be [C, F, P]", path);
    for (size_t i = 0; i < ids.size(); ++i) kp.person_ids[i] = static_cast<int32_t>(ids[i]);
  }
  return kp;
}

// The project's 2D npz a block of frames at a time. Camera c's frames are one contiguous run of `keypoints2d`
// [C, F, P, K, 3] (and of `person_ids` [C, F, P]), so each camera has its own stream, moved to its run when
// opened. The last camera's streams pass every byte of their member, so their finish() checks the CRCs.
class NpzKeypoints2DBlocks final : public Keypoints2DBlocks {
 public:
  NpzKeypoints2DBlocks(const std::string& path, std::unique_ptr<NpzArrayStream> first, bool has_ids,
                       const std::string& out_layout, double fps)
      : path_(path), out_layout_(out_layout) {
    const NpyArray& a = first->header();
    check_npz_shape(path, a);
    C_ = a.shape[0];
    F_ = a.shape[1];
    P_ = a.shape[2];
    K_ = a.shape[3];
    file_.resize(C_, 0, P_, K_);
    read_npz_header(path, read_npz(path, {"keypoints2d", "person_ids"}), file_);
    if (fps > 0) file_.fps = fps;
    header_ = file_;
    header_.frames = F_;
    if (file_.layout != out_layout) {
      header_.layout = out_layout;
      header_.num_keypoints = get_layout(out_layout).size();
      layout_map_ = layout_mapping(get_layout(file_.layout), get_layout(out_layout));
    }
    const int64_t row = P_ * K_ * 3;
    keypoints_.push_back(std::move(first));
    for (int64_t c = 1; c < C_; ++c) {
      keypoints_.push_back(std::make_unique<NpzArrayStream>(path, "keypoints2d"));
      keypoints_.back()->skip(c * F_ * row);
    }
    if (has_ids) {
      for (int64_t c = 0; c < C_; ++c) {
        ids_.push_back(std::make_unique<NpzArrayStream>(path, "person_ids"));
        if (c == 0)
          SF_THROW_IF(ids_[0]->header().numel() != C_ * F_ * P_ || !ids_[0]->header().is_numeric(),
                      "{}: 'person_ids' must be [C, F, P]", path);
        ids_.back()->skip(c * F_ * P_);
      }
    }
  }

  const MultiViewKeypoints2D& header() const override { return header_; }

  void read(int64_t first, int64_t count, MultiViewKeypoints2D& block) override {
    SF_CHECK(first == next_ && count >= 0 && first + count <= F_);
    next_ = first + count;
    MultiViewKeypoints2D& raw = layout_map_.empty() ? block : file_;
    raw.layout = file_.layout;
    raw.fps = file_.fps;
    raw.camera_names = file_.camera_names;
    raw.resize(C_, count, P_, K_);
    const int64_t n = count * P_ * K_ * 3;
    values_.resize(static_cast<size_t>(std::max(n, count * P_)));
    for (int64_t c = 0; c < C_; ++c) {
      keypoints_[c]->read(values_.data(), n);
      set_kps(raw.data.data() + c * n, values_.data(), n);
      if (ids_.empty()) continue;
      ids_values_.resize(static_cast<size_t>(count * P_));
      ids_[c]->read(ids_values_.data(), count * P_);
      for (int64_t i = 0; i < count * P_; ++i) raw.person_ids[c * count * P_ + i] = static_cast<int32_t>(ids_values_[i]);
    }
    raw.validate(fmt::format("{} (frames {}..{})", path_, first, first + count - 1));
    if (layout_map_.empty()) return;
    block.layout = out_layout_;
    block.fps = raw.fps;
    block.camera_names = raw.camera_names;
    block.resize(C_, count, P_, static_cast<int64_t>(layout_map_.size()));
    block.person_ids = raw.person_ids;
    for (int64_t c = 0; c < C_; ++c)
      for (int64_t f = 0; f < count; ++f)
        for (int64_t p = 0; p < P_; ++p)
          for (size_t k = 0; k < layout_map_.size(); ++k)
            if (layout_map_[k] >= 0) std::copy_n(raw.at(c, f, p, layout_map_[k]), 3, block.at(c, f, p, int64_t(k)));
  }

  void finish() override {
    SF_CHECK(next_ == F_);
    keypoints_.back()->finish();
    if (!ids_.empty()) ids_.back()->finish();
  }

 private:
  std::string path_, out_layout_;
  int64_t C_ = 0, F_ = 0, P_ = 0, K_ = 0, next_ = 0;
  MultiViewKeypoints2D file_, header_;  // file_: the file's layout (and a block in it when re-laid out)
  std::vector<int> layout_map_;         // output keypoint -> file keypoint (-1 none); empty: same layout
  std::vector<std::unique_ptr<NpzArrayStream>> keypoints_, ids_;
  std::vector<double> values_;
  std::vector<int64_t> ids_values_;
};


bool has_json_files(const fs::path& dir) {
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && lower(e.path().extension().string()) == ".json") return true;
  return false;
}

}  // namespace

MultiViewKeypoints2D read_keypoints2d(const std::vector<std::string>& sources, const Keypoints2DReadOptions& opt) {
  SF_THROW_IF(sources.empty(), "2D keypoints: no sources given");
  SF_THROW_IF(opt.layout.empty(), "2D keypoints: the layout of the files must be given (e.g. body25b, coco17)");
  const KeypointLayout& in_layout = get_layout(opt.layout);
  const std::string out_name = opt.output_layout.empty() ? opt.layout : opt.output_layout;
  const KeypointLayout& out_layout = get_layout(out_name);

  if (sources.size() == 1 && lower(fs::path(sources[0]).extension().string()) == ".npz") {
    MultiViewKeypoints2D kp = read_npz_source(sources[0]);
    kp.validate(sources[0]);
    if (opt.fps > 0) kp.fps = opt.fps;
    if (kp.layout == out_name) return kp;  // moved; the conditional operator would copy it
    return convert_layout(kp, out_name);
  }
  // Expand a folder of camera folders.
  std::vector<std::string> cams;
  for (const auto& s : sources) {
    SF_THROW_IF(!path_exists(s), "{}: 2D keypoint source not found (missing camera folder or file?)", s);
    if (fs::is_directory(s) && !has_json_files(s)) {
      std::vector<std::string> subs, empty_subs;
      for (const auto& e : fs::directory_iterator(s))
        if (e.is_directory()) (has_json_files(e.path()) ? subs : empty_subs).push_back(e.path().string());
      SF_THROW_IF(subs.empty(), "{}: neither .json files nor camera sub-folders with .json files", s);
      // A camera folder without any file would silently drop that camera (and pair the others with the wrong
      // calibration cameras): name it.
      std::sort(empty_subs.begin(), empty_subs.end());
      SF_THROW_IF(!empty_subs.empty(), "{}: camera folder without .json files (the other camera folders of {} have "
                  "one OpenPose file per frame)", empty_subs[0], s);
      std::sort(subs.begin(), subs.end(), [](const std::string& a, const std::string& b) {
        const int64_t na = last_number(fs::path(a).filename().string()), nb = last_number(fs::path(b).filename().string());
        return na != nb ? na < nb : a < b;
      });
      cams.insert(cams.end(), subs.begin(), subs.end());
    } else {
      cams.push_back(s);
    }
  }
  bool out_has_hands = false;
  for (const auto& n : out_layout.names)
    if (n.find("hand_root") != std::string::npos || n.find("thumb4") != std::string::npos) out_has_hands = true;
  const bool hands = opt.openpose_hands && out_has_hands && in_layout.index("left_hand_root") < 0;

  std::vector<View> views;
  for (const auto& c : cams) {
    const std::string ext = lower(fs::path(c).extension().string());
    if (fs::is_directory(c)) views.push_back(read_openpose_folder(c, in_layout.names, hands, opt));
    else if (ext == ".json") views.push_back(read_json_file(c, in_layout.names));
    else if (ext == ".csv") views.push_back(read_csv_file(c, in_layout.names));
    else SF_THROW("{}: unknown 2D keypoint source (expected a folder of OpenPose .json, a .json, a .csv or a .npz)", c);
  }

  // Frame alignment by number.
  int64_t lo = std::numeric_limits<int64_t>::max(), hi = std::numeric_limits<int64_t>::min();
  size_t P = 0;
  for (const auto& v : views) {
    for (int64_t n : v.numbers) {
      lo = std::min(lo, n);
      hi = std::max(hi, n);
    }
    for (const auto& fr : v.frames) P = std::max(P, fr.size());
  }
  // A frame span far beyond the frames present is a corrupt number, not a sparse capture: refused before the
  // [C, F, P, K, 3] array is allocated (frame numbers come from file names and JSON fields).
  size_t present = 0;
  for (const auto& v : views) present = std::max(present, v.frames.size());
  SF_THROW_IF(lo <= hi && uint64_t(hi) - uint64_t(lo) >= 100 * uint64_t(present) + 1000,
              "{}: frame numbers span {}..{} but only {} frames are present (a frame number is corrupt)",
              fmt::join(cams, ", "), lo, hi, present);
  MultiViewKeypoints2D kp;
  const int64_t F = views.empty() || lo > hi ? 0 : hi - lo + 1;
  kp.resize(static_cast<int64_t>(views.size()), F, static_cast<int64_t>(P), out_layout.size());
  kp.layout = out_name;
  kp.fps = opt.fps;
  for (size_t c = 0; c < views.size(); ++c) {
    View& v = views[c];
    kp.camera_names[c] = v.name;
    if (static_cast<int64_t>(v.frames.size()) != F) {
      const std::string msg = fmt::format("camera '{}' ({}) has {} frames where the capture spans {} (frames {}..{}); "
                                          "its missing frames are empty", v.name, cams[c], v.frames.size(), F, lo, hi);
      SF_THROW_IF(opt.strict_frames, "{}", msg);
      log_warn(msg);
    }
    if (v.normalised || !v.pixel_centre) {
      // MediaPipe-style: decide normalised vs pixels from the value range.
      double mx = 0;
      for (const auto& fr : v.frames)
        for (const auto& p : fr)
          for (size_t i = 0; i < p.kps.size(); i += 3)
            if (p.kps[i + 2] > 0) mx = std::max({mx, std::abs(double(p.kps[i])), std::abs(double(p.kps[i + 1]))});
      const bool normalised = mx > 0 && mx <= 2.0;
      SF_THROW_IF(normalised && (opt.image_width <= 0 || opt.image_height <= 0),
                  "{}: coordinates are normalised to [0, 1]; the image size is needed to convert them to pixels", cams[c]);
      v.normalised = normalised;
    }
    std::vector<int> map(out_layout.size(), -1);
    for (int k = 0; k < out_layout.size(); ++k) {
      auto it = std::find(v.names.begin(), v.names.end(), out_layout.names[k]);
      if (it != v.names.end()) map[k] = static_cast<int>(it - v.names.begin());
    }
    for (size_t i = 0; i < v.frames.size(); ++i) {
      const int64_t f = v.numbers[i] - lo;
      for (size_t p = 0; p < v.frames[i].size(); ++p) {
        const Person& person = v.frames[i][p];
        kp.person_id(c, f, p) = person.id;
        for (int k = 0; k < out_layout.size(); ++k) {
          if (map[k] < 0) continue;
          const float* s = person.kps.data() + 3 * map[k];
          float* d = kp.at(c, f, p, k);
          if (!(s[2] > 0.f)) continue;
          if (v.normalised) {
            d[0] = s[0] * opt.image_width;
            d[1] = s[1] * opt.image_height;
          } else {
            d[0] = s[0] + (v.pixel_centre ? kPixelShift : 0.f);
            d[1] = s[1] + (v.pixel_centre ? kPixelShift : 0.f);
          }
          d[2] = s[2];
          if (!std::isfinite(d[0]) || !std::isfinite(d[1])) {  // normalised x image size beyond float: missing
            d[0] = d[1] = kNaNf;
            d[2] = 0.f;
          }
        }
      }
    }
  }
  kp.validate(fmt::format("{}", fmt::join(cams, ", ")));
  return kp;
}

std::unique_ptr<Keypoints2DBlocks> open_keypoints2d(const std::vector<std::string>& sources,
                                                    const Keypoints2DReadOptions& opt) {
  if (sources.size() == 1 && lower(fs::path(sources[0]).extension().string()) == ".npz") {
    SF_THROW_IF(opt.layout.empty(), "2D keypoints: the layout of the files must be given (e.g. body25b, coco17)");
    const std::string& path = sources[0];
    const std::string out_name = opt.output_layout.empty() ? opt.layout : opt.output_layout;
    get_layout(opt.layout);
    get_layout(out_name);
    const std::vector<std::string> keys = npz_keys(path);
    const bool has = std::find(keys.begin(), keys.end(), "keypoints2d") != keys.end();
    const bool has_ids = std::find(keys.begin(), keys.end(), "person_ids") != keys.end();
    if (has) {
      auto first = std::make_unique<NpzArrayStream>(path, "keypoints2d");
      const bool fortran = first->fortran_order() || (has_ids && NpzArrayStream(path, "person_ids").fortran_order());
      if (!fortran) return std::make_unique<NpzKeypoints2DBlocks>(path, std::move(first), has_ids, out_name, opt.fps);
    }
    // No keypoints2d (read_keypoints2d names what is missing), or Fortran order: read whole.
  }
  return std::make_unique<MemoryKeypoints2DBlocks>(read_keypoints2d(sources, opt));
}

void write_keypoints2d_npz(const std::string& path, const MultiViewKeypoints2D& kp) {
  kp.validate(path);
  NpzWriter npz(path);  // the arrays are deflated from kp's own vectors, not copied first
  npz.add_view("keypoints2d", kp.data, {kp.cameras(), kp.frames, kp.persons, kp.num_keypoints, 3});
  npz.add_view("person_ids", kp.person_ids, {kp.cameras(), kp.frames, kp.persons});
  npz.add("camera_names", NpyArray::from_strings(kp.camera_names));
  npz.add("layout", NpyArray::scalar_string(kp.layout));
  npz.add("fps", NpyArray::scalar_double(kp.fps));
  npz.commit();
}

}  // namespace skelformer
