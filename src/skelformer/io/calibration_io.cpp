#include "skelformer/io/calibration_io.h"

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#if SKELFORMER_HAVE_YAML_CPP
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>
#endif
#include <toml++/toml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/log.h"

namespace skelformer {

namespace fs = std::filesystem;

namespace {

constexpr double kPixelShift = 0.5;  // OpenCV centre convention -> project corner convention

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// Applies the unit rule and the pixel shift, then validates every camera.
void finish_cameras(std::vector<Camera>& cams, const std::string& path, const CalibrationReadOptions& opt,
                    const std::string& declared_units = "") {
  SF_THROW_IF(cams.empty(), "{}: no cameras found", path);
  std::string units = opt.units;
  SF_THROW_IF(units != "auto" && units != "m" && units != "mm", "{}: units must be auto, m or mm, got '{}'", path, units);
  if (units == "auto" && !declared_units.empty()) units = declared_units;
  if (units == "auto") {
    std::vector<double> d;
    for (const auto& c : cams) d.push_back(c.t.norm());
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    units = d[d.size() / 2] > 50.0 ? "mm" : "m";
    if (units == "mm")
      log_info(fmt::format("{}: median camera distance {:.0f} suggests millimetres (FreeMoCap); converting to metres "
                           "(use --calib-units m to keep the values)", path, d[d.size() / 2]));
  }
  for (auto& c : cams) {
    if (units == "mm") c.t /= 1000.0;
    c.K(0, 2) += kPixelShift;
    c.K(1, 2) += kPixelShift;
    c.validate(path);
  }
  for (size_t i = 0; i < cams.size(); ++i)
    for (size_t j = i + 1; j < cams.size(); ++j)
      SF_THROW_IF(cams[i].name == cams[j].name, "{}: camera name '{}' appears twice", path, cams[i].name);
}

// ---- TOML -------------------------------------------------------------------------------------------------

std::vector<double> toml_numbers(const toml::node* n, const std::string& where, const std::string& field, size_t min_n,
                                 size_t max_n) {
  SF_THROW_IF(!n, "{}: missing field '{}'", where, field);
  const toml::array* a = n->as_array();
  SF_THROW_IF(!a, "{}: field '{}' must be an array of numbers", where, field);
  std::vector<double> v;
  for (const auto& e : *a) {
    auto d = e.value<double>();
    SF_THROW_IF(!d, "{}: field '{}' must hold numbers only", where, field);
    SF_THROW_IF(!std::isfinite(*d), "{}: field '{}' holds {} at index {}, expected finite numbers", where, field, *d,
                v.size());
    v.push_back(*d);
  }
  SF_THROW_IF(v.size() < min_n || v.size() > max_n, "{}: field '{}' has {} numbers, expected {}", where, field, v.size(),
              min_n == max_n ? std::to_string(min_n) : fmt::format("{} to {}", min_n, max_n));
  return v;
}

Eigen::Matrix3d toml_matrix3(const toml::node* n, const std::string& where, const std::string& field) {
  SF_THROW_IF(!n, "{}: missing field '{}'", where, field);
  const toml::array* a = n->as_array();
  SF_THROW_IF(!a || a->size() != 3, "{}: field '{}' must be a 3x3 array", where, field);
  Eigen::Matrix3d M;
  for (int r = 0; r < 3; ++r) {
    const auto row = toml_numbers(a->get(r), where, field + "[" + std::to_string(r) + "]", 3, 3);
    for (int c = 0; c < 3; ++c) M(r, c) = row[c];
  }
  return M;
}

// ---- JSON -------------------------------------------------------------------------------------------------

std::vector<double> json_numbers(const nlohmann::json& j, const std::string& where, const std::string& field,
                                 size_t min_n, size_t max_n) {
  SF_THROW_IF(!j.is_array(), "{}: field '{}' must be an array of numbers", where, field);
  std::vector<double> v;
  for (const auto& e : j) {
    SF_THROW_IF(!e.is_number(), "{}: field '{}' must hold numbers only", where, field);
    v.push_back(e.get<double>());
  }
  SF_THROW_IF(v.size() < min_n || v.size() > max_n, "{}: field '{}' has {} numbers, expected {}", where, field, v.size(),
              min_n == max_n ? std::to_string(min_n) : fmt::format("{} to {}", min_n, max_n));
  return v;
}

Camera json_camera(const nlohmann::json& j, const std::string& default_name, const std::string& path) {
  Camera c;
  c.name = j.contains("name") && j["name"].is_string() ? j["name"].get<std::string>() : default_name;
  const std::string where = fmt::format("{}: camera '{}'", path, c.name);
  SF_THROW_IF(!j.is_object(), "{}: must be an object", where);
  auto need = [&](const char* f) -> const nlohmann::json& {
    SF_THROW_IF(!j.contains(f), "{}: missing field '{}'", where, f);
    return j[f];
  };
  if (j.contains("size")) {
    const auto s = json_numbers(j["size"], where, "size", 2, 2);
    c.width = static_cast<int>(std::lround(s[0]));
    c.height = static_cast<int>(std::lround(s[1]));
  }
  const auto& m = need("matrix");
  SF_THROW_IF(!m.is_array() || m.size() != 3, "{}: field 'matrix' must be 3x3", where);
  for (int r = 0; r < 3; ++r) {
    const auto row = json_numbers(m[r], where, "matrix", 3, 3);
    for (int k = 0; k < 3; ++k) c.K(r, k) = row[k];
  }
  if (j.contains("distortions")) c.dist = json_numbers(j["distortions"], where, "distortions", 0, 8);
  const auto& rot = need("rotation");
  if (rot.is_array() && rot.size() == 3 && rot[0].is_array()) {
    for (int r = 0; r < 3; ++r) {
      const auto row = json_numbers(rot[r], where, "rotation", 3, 3);
      for (int k = 0; k < 3; ++k) c.R(r, k) = row[k];
    }
  } else {
    const auto r = json_numbers(rot, where, "rotation", 3, 3);
    c.R = rodrigues_to_matrix(Eigen::Vector3d(r[0], r[1], r[2]));
  }
  const auto t = json_numbers(need("translation"), where, "translation", 3, 3);
  c.t = Eigen::Vector3d(t[0], t[1], t[2]);
  if (j.contains("fisheye")) {
    SF_THROW_IF(!j["fisheye"].is_boolean(), "{}: field 'fisheye' must be true or false", where);
    c.fisheye = j["fisheye"].get<bool>();
  }
  return c;
}

// ---- OpenCV FileStorage -----------------------------------------------------------------------------------

#if SKELFORMER_HAVE_YAML_CPP
// Records whether each YAML document's top-level node is a map (or empty), from yaml-cpp's parse events.
class TopLevelMaps : public YAML::EventHandler {
 public:
  bool all_maps = true;
  void OnDocumentStart(const YAML::Mark&) override { depth_ = 0; }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override { top_level_is_not_a_map(); }
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t, const std::string&) override {
    top_level_is_not_a_map();
  }
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
    top_level_is_not_a_map();
    ++depth_;
  }
  void OnSequenceEnd() override { --depth_; }
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
    ++depth_;
  }
  void OnMapEnd() override { --depth_; }

 private:
  void top_level_is_not_a_map() {
    if (depth_ == 0) all_maps = false;
  }
  int depth_ = 0;
};

// Parses `yaml` (the file without its directive line) with yaml-cpp, one document at a time, and throws Error
// unless it is well-formed YAML whose documents are maps. yaml-cpp 0.7 does not always advance: a document that
// starts with a stray ',' is returned as an empty document again and again (YAML::LoadAll never ends). A stream
// holds at most one document more than its lines that start with '---' or '...', so more is that loop.
void check_yaml_maps(const std::string& yaml, const std::string& path) {
  // A line that starts with '---' or '...' must be a document marker (alone, or followed by a space or tab):
  // OpenCV 4.6 loops forever on "...- x" after a sequence, which yaml-cpp reads as a plain scalar.
  size_t max_documents = 1;
  for (size_t at = 0, line = 1; at < yaml.size(); ++line) {
    if (yaml.compare(at, 3, "---") == 0 || yaml.compare(at, 3, "...") == 0) {
      ++max_documents;
      const char next = at + 3 < yaml.size() ? yaml[at + 3] : '\n';
      SF_THROW_IF(next != '\n' && next != '\r' && next != ' ' && next != '\t',
                  "{}: line {} starts with '{}' but is not a document marker (expected '{}' alone on its line or "
                  "followed by a space)", path, line, yaml.substr(at, 3), yaml.substr(at, 3));
    }
    const size_t eol = yaml.find('\n', at);
    if (eol == std::string::npos) break;
    at = eol + 1;
  }
  std::istringstream in(yaml);
  TopLevelMaps maps;
  try {
    YAML::Parser parser(in);
    for (size_t documents = 0; parser.HandleNextDocument(maps);)
      SF_THROW_IF(++documents > max_documents, "{}: malformed YAML: the parser cannot get past a token at the top "
                  "level (e.g. a stray ',' outside a [ ] or {{ }} list)", path);
  } catch (const YAML::Exception& e) {
    SF_THROW("{}: malformed YAML at line {}, column {}: {}", path, e.mark.line + 1, e.mark.column + 1, e.msg);
  }
  SF_THROW_IF(!maps.all_maps, "{}: the YAML document is not a map of named fields", path);
}
#endif

cv::FileStorage open_storage(const std::string& path) {
  SF_THROW_IF(!path_exists(path), "{}: file not found", path);
  // YAML and XML are text: no C0 control character but tab, LF and CR. OpenCV's YAML reader loops forever on
  // some of them (a form feed after the %YAML line), so they are refused before it sees the file.
  const std::string text = read_file(path);
  for (size_t i = 0; i < text.size(); ++i) {
    const unsigned char ch = static_cast<unsigned char>(text[i]);
    SF_THROW_IF((ch < 0x20 && ch != '\t' && ch != '\n' && ch != '\r') || ch == 0x7f,
                "{}: byte {} (0x{:02x}) is a control character, expected a YAML or XML text file", path, i, int(ch));
  }
#if SKELFORMER_HAVE_YAML_CPP
  // OpenCV 4.6's YAML reader loops forever on some malformed files (a sequence entry after a map key at another
  // indentation); a file that a conforming YAML parser rejects is refused before OpenCV reads it. OpenCV writes
  // its own directive line "%YAML:1.0", which is not YAML's "%YAML 1.0": it is skipped for this check.
  if (lower(fs::path(path).extension().string()) != ".xml") {
    std::string yaml = text;
    // OpenCV writes every YAML FileStorage (EasyMocap's files included) with the directive line first.
    SF_THROW_IF(yaml.rfind("%YAML", 0) != 0, "{}: line 1 is not '%YAML:1.0' (an OpenCV FileStorage YAML file starts "
                "with it)", path);
    {
      const size_t eol = std::min(yaml.find('\n'), yaml.size());
      std::string directive = yaml.substr(0, eol);
      if (!directive.empty() && directive.back() == '\r') directive.pop_back();
      const bool known = directive.size() == 9 && (directive[5] == ':' || directive[5] == ' ') &&
                         directive.compare(6, 2, "1.") == 0 && std::isdigit(static_cast<unsigned char>(directive[8]));
      SF_THROW_IF(!known, "{}: line 1 is '{}', expected the YAML directive '%YAML:1.0'", path, directive.substr(0, 40));
      yaml.erase(0, eol);
    }
    check_yaml_maps(yaml, path);  // the top level of a FileStorage is a map of named fields
  }
#endif
  try {
    cv::FileStorage fs(path, cv::FileStorage::READ);
    SF_THROW_IF(!fs.isOpened(), "{}: cannot be read as an OpenCV FileStorage (YAML/XML) file", path);
    return fs;
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {  // cv::Exception, and std::length_error from hostile string lengths
    SF_THROW("{}: malformed OpenCV FileStorage file: {}", path, e.what());
  }
}

cv::Mat storage_mat(const cv::FileStorage& fs, const std::string& key, const std::string& where, bool required) {
  cv::FileNode n = fs[key];
  if (n.empty()) {
    SF_THROW_IF(required, "{}: missing field '{}'", where, key);
    return {};
  }
  cv::Mat m;
  // An opencv-matrix node's rows and cols are taken on trust by OpenCV, which allocates rows x cols before it
  // looks at `data`: a header claiming 10^9 x 10^9 must be refused here.
  if (n.isMap()) {
    cv::FileNode rows = n["rows"], cols = n["cols"], data = n["data"];
    SF_THROW_IF(!rows.isInt() || !cols.isInt() || !data.isSeq(),
                "{}: field '{}' is not an opencv-matrix (expected integer rows and cols and a data list)", where, key);
    const int64_t r = int(rows), c = int(cols);
    SF_THROW_IF(r < 0 || c < 0 || r > 4096 || c > 4096 || int64_t(data.size()) < r * c,
                "{}: field '{}' claims {} x {} values but holds {} (a calibration matrix is at most 4096 x 4096)", where,
                key, r, c, data.size());
  }
  try {
    if (n.isSeq()) {
      std::vector<double> v;
      n >> v;
      m = cv::Mat(v, true);
    } else {
      n >> m;
    }
  } catch (const std::exception& e) {  // cv::Exception, std::length_error
    SF_THROW("{}: field '{}' is not a matrix: {}", where, key, e.what());
  }
  SF_THROW_IF(m.empty() && required, "{}: field '{}' is empty", where, key);
  if (!m.empty()) m.convertTo(m, CV_64F);
  return m;
}

std::vector<double> mat_values(const cv::Mat& m) {
  std::vector<double> v;
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c) v.push_back(m.at<double>(r, c));
  return v;
}

Eigen::Matrix3d mat3(const cv::Mat& m, const std::string& where, const std::string& key) {
  SF_THROW_IF(m.total() != 9, "{}: field '{}' must be 3x3, got {}x{}", where, key, m.rows, m.cols);
  const auto v = mat_values(m);
  Eigen::Matrix3d M;
  for (int i = 0; i < 9; ++i) M(i / 3, i % 3) = v[i];
  return M;
}

Eigen::Matrix3d rotation_from(const cv::Mat& m, const std::string& where, const std::string& key) {
  if (m.total() == 9) return mat3(m, where, key);
  SF_THROW_IF(m.total() != 3, "{}: field '{}' must be a Rodrigues vector (3) or a 3x3 matrix, got {} values", where,
              key, m.total());
  const auto v = mat_values(m);
  return rodrigues_to_matrix(Eigen::Vector3d(v[0], v[1], v[2]));
}

Eigen::Vector3d vec3(const cv::Mat& m, const std::string& where, const std::string& key) {
  SF_THROW_IF(m.total() != 3, "{}: field '{}' must hold 3 values, got {}", where, key, m.total());
  const auto v = mat_values(m);
  return {v[0], v[1], v[2]};
}

std::vector<std::string> storage_names(const cv::FileStorage& fs, const std::string& path) {
  std::vector<std::string> names;
  cv::FileNode n = fs["names"];
  SF_THROW_IF(n.empty() || !n.isSeq(), "{}: missing field 'names' (the list of camera names)", path);
  for (const auto& e : n) {
    std::string s;
    if (e.isString()) s = static_cast<std::string>(e);
    else if (e.isInt()) s = std::to_string(static_cast<int>(e));
    else SF_THROW("{}: 'names' must list strings", path);
    names.push_back(s);
  }
  return names;
}

}  // namespace

std::vector<Camera> read_calibration_toml(const std::string& path, const CalibrationReadOptions& opt) {
  SF_THROW_IF(!path_exists(path), "{}: calibration file not found", path);
  toml::table tbl;
  try {
    tbl = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    SF_THROW("{}: malformed TOML at line {}: {}", path, e.source().begin.line, e.description());
  }
  std::vector<Camera> cams;
  for (const auto& [key, node] : tbl) {
    const std::string k(key.str());
    if (k == "metadata") continue;
    const toml::table* t = node.as_table();
    if (!t) continue;
    Camera c;
    c.name = k;
    if (auto n = (*t)["name"].value<std::string>()) c.name = *n;
    const std::string where = fmt::format("{}: camera '{}'", path, c.name);
    if (t->contains("size")) {
      const auto s = toml_numbers(t->get("size"), where, "size", 2, 2);
      c.width = static_cast<int>(std::lround(s[0]));
      c.height = static_cast<int>(std::lround(s[1]));
    }
    c.K = toml_matrix3(t->get("matrix"), where, "matrix");
    if (t->contains("distortions")) c.dist = toml_numbers(t->get("distortions"), where, "distortions", 0, 8);
    const auto r = toml_numbers(t->get("rotation"), where, "rotation", 3, 3);
    c.R = rodrigues_to_matrix(Eigen::Vector3d(r[0], r[1], r[2]));
    const auto tr = toml_numbers(t->get("translation"), where, "translation", 3, 3);
    c.t = Eigen::Vector3d(tr[0], tr[1], tr[2]);
    if (t->contains("fisheye")) {
      auto fe = (*t)["fisheye"].value<bool>();
      SF_THROW_IF(!fe, "{}: field 'fisheye' must be true or false", where);
      c.fisheye = *fe;
    }
    cams.push_back(std::move(c));
  }
  finish_cameras(cams, path, opt);
  return cams;
}

std::vector<Camera> read_calibration_json(const std::string& path, const CalibrationReadOptions& opt) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_file(path));
  } catch (const nlohmann::json::exception& e) {  // parse_error, out_of_range (number overflow)
    SF_THROW("{}: malformed JSON: {}", path, e.what());
  }
  SF_THROW_IF(!j.is_object(), "{}: expected a JSON object with 'cameras'", path);
  std::string units;
  if (j.contains("units")) {
    SF_THROW_IF(!j["units"].is_string(), "{}: 'units' must be \"m\" or \"mm\"", path);
    units = j["units"].get<std::string>();
  }
  std::vector<Camera> cams;
  if (j.contains("cameras")) {
    SF_THROW_IF(!j["cameras"].is_array(), "{}: 'cameras' must be an array", path);
    int i = 0;
    for (const auto& c : j["cameras"]) cams.push_back(json_camera(c, "cam" + std::to_string(i++), path));
  } else {
    for (const auto& [name, c] : j.items())
      if (c.is_object() && name != "metadata") cams.push_back(json_camera(c, name, path));
  }
  finish_cameras(cams, path, opt, units);
  return cams;
}

std::vector<Camera> read_calibration_easymocap(const std::string& intri_path, const std::string& extri_path,
                                               const CalibrationReadOptions& opt) {
  cv::FileStorage in = open_storage(intri_path), ex = open_storage(extri_path);
  const auto names = storage_names(in, intri_path);
  std::vector<Camera> cams;
  for (const auto& n : names) {
    Camera c;
    c.name = n;
    const std::string wi = fmt::format("{}: camera '{}'", intri_path, n), we = fmt::format("{}: camera '{}'", extri_path, n);
    c.K = mat3(storage_mat(in, "K_" + n, wi, true), wi, "K_" + n);
    cv::Mat d = storage_mat(in, "dist_" + n, wi, false);
    if (d.empty()) d = storage_mat(in, "D_" + n, wi, false);
    c.dist = mat_values(d);
    SF_THROW_IF(c.dist.size() > 8, "{}: field 'dist_{}' has {} values, expected at most 8", wi, n, c.dist.size());
    if (!in["H_" + n].empty()) c.height = static_cast<int>(in["H_" + n]);
    if (!in["W_" + n].empty()) c.width = static_cast<int>(in["W_" + n]);
    cv::Mat R = storage_mat(ex, "Rot_" + n, we, false);
    if (R.empty()) R = storage_mat(ex, "R_" + n, we, true);
    c.R = rotation_from(R, we, "R_" + n);
    c.t = vec3(storage_mat(ex, "T_" + n, we, true), we, "T_" + n);
    cams.push_back(std::move(c));
  }
  finish_cameras(cams, intri_path, opt);
  return cams;
}

std::vector<Camera> read_calibration_opencv(const std::string& path, const CalibrationReadOptions& opt) {
  cv::FileStorage fs = open_storage(path);
  if (!fs["names"].empty()) {  // EasyMocap keys in a single file
    return read_calibration_easymocap(path, path, opt);
  }
  Camera c;
  c.name = fs::path(path).stem().string();
  const std::string where = fmt::format("{}: camera '{}'", path, c.name);
  cv::Mat K = storage_mat(fs, "camera_matrix", where, false);
  if (K.empty()) K = storage_mat(fs, "K", where, true);
  c.K = mat3(K, where, "camera_matrix");
  for (const char* key : {"distortion_coefficients", "dist", "D"}) {
    cv::Mat d = storage_mat(fs, key, where, false);
    if (!d.empty()) {
      c.dist = mat_values(d);
      break;
    }
  }
  SF_THROW_IF(c.dist.size() > 8, "{}: distortion has {} values, expected at most 8", where, c.dist.size());
  if (!fs["image_width"].empty()) c.width = static_cast<int>(fs["image_width"]);
  if (!fs["image_height"].empty()) c.height = static_cast<int>(fs["image_height"]);
  cv::Mat R = storage_mat(fs, "rvec", where, false);
  if (R.empty()) R = storage_mat(fs, "R", where, false);
  if (!R.empty()) c.R = rotation_from(R, where, "rvec");
  cv::Mat T = storage_mat(fs, "tvec", where, false);
  if (T.empty()) T = storage_mat(fs, "T", where, false);
  if (!T.empty()) c.t = vec3(T, where, "tvec");
  if (!fs["fisheye"].empty()) c.fisheye = static_cast<int>(fs["fisheye"]) != 0;
  std::vector<Camera> cams{c};
  finish_cameras(cams, path, opt);
  return cams;
}

namespace {
std::vector<Camera> read_calibration_any(const std::string& path, const CalibrationReadOptions& opt) {
  const fs::path p(path);
  if (fs::is_directory(p)) {
    const fs::path in = p / "intri.yml", ex = p / "extri.yml";
    SF_THROW_IF(!fs::exists(in) || !fs::exists(ex), "{}: a calibration folder must hold EasyMocap intri.yml and extri.yml", path);
    return read_calibration_easymocap(in.string(), ex.string(), opt);
  }
  const std::string ext = lower(p.extension().string()), stem = lower(p.stem().string());
  if (ext == ".toml") return read_calibration_toml(path, opt);
  if (ext == ".json") return read_calibration_json(path, opt);
  if (ext == ".yml" || ext == ".yaml" || ext == ".xml") {
    if (stem == "intri" || stem == "extri") {
      const fs::path in = p.parent_path() / ("intri" + p.extension().string());
      const fs::path ex = p.parent_path() / ("extri" + p.extension().string());
      SF_THROW_IF(!fs::exists(in) || !fs::exists(ex), "{}: EasyMocap calibration needs both {} and {}", path,
                  in.string(), ex.string());
      return read_calibration_easymocap(in.string(), ex.string(), opt);
    }
    return read_calibration_opencv(path, opt);
  }
  SF_THROW("{}: unknown calibration format '{}' (expected .toml, .json, .yml/.yaml/.xml or an EasyMocap folder)", path, ext);
}
}  // namespace

std::vector<Camera> read_calibration(const std::string& path, const CalibrationReadOptions& opt) {
  SF_THROW_IF(!path_exists(path), "{}: calibration file not found", path);
  try {
    return read_calibration_any(path, opt);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {  // a parsing library's own exception (OpenCV, toml++, JSON) missed above
    SF_THROW("{}: malformed calibration file: {}", path, e.what());
  }
}

void write_calibration_toml(const std::string& path, const std::vector<Camera>& cams) {
  std::ostringstream o;
  o.precision(17);
  auto row = [&](const std::vector<double>& v) {
    std::string s = "[";
    for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : " ") + fmt::format("{}", v[i]);
    return s + "]";
  };
  for (const auto& c : cams) {
    c.validate(path);
    Eigen::Matrix3d K = c.K;
    K(0, 2) -= kPixelShift;
    K(1, 2) -= kPixelShift;
    const Eigen::Vector3d r = matrix_to_rodrigues(c.R);
    o << "[" << c.name << "]\n";
    o << "name = \"" << c.name << "\"\n";
    o << "size = " << row({double(c.width), double(c.height)}) << "\n";
    o << "matrix = [" << row({K(0, 0), K(0, 1), K(0, 2)}) << ", " << row({K(1, 0), K(1, 1), K(1, 2)}) << ", "
      << row({K(2, 0), K(2, 1), K(2, 2)}) << "]\n";
    o << "distortions = " << (c.dist.empty() ? "[ 0.0, 0.0, 0.0, 0.0]" : row(c.dist)) << "\n";
    o << "rotation = " << row({r.x(), r.y(), r.z()}) << "\n";
    o << "translation = " << row({c.t.x(), c.t.y(), c.t.z()}) << "\n";
    o << "fisheye = " << (c.fisheye ? "true" : "false") << "\n\n";
  }
  o << "[metadata]\nadjusted = false\nerror = 0.0\n";
  write_file_atomic(path, o.str());
}

}  // namespace skelformer
