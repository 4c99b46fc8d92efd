#include "skelformer/triangulation/sequence.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <functional>
#include <map>
#include <memory>
#include <numeric>

#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/core/quantile_histogram.h"

namespace skelformer {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

// The last run of digits of a name as a number, -1 when there is none.
long last_number(const std::string& s) {
  int end = static_cast<int>(s.size()) - 1;
  while (end >= 0 && !std::isdigit(static_cast<unsigned char>(s[end]))) --end;
  if (end < 0) return -1;
  int begin = end;
  while (begin > 0 && std::isdigit(static_cast<unsigned char>(s[begin - 1]))) --begin;
  return std::stol(s.substr(begin, end - begin + 1));
}

struct Track {
  std::vector<Eigen::Vector3d> last;  // [K] last known positions (NaN unseen)
};

// Median distance of the keypoints seen in both (robust to the rough triangulation's outlier keypoints).
double track_distance(const Track& t, const FramePerson& p) {
  std::vector<double> d;
  for (size_t k = 0; k < t.last.size() && k < p.joints.size(); ++k)
    if (t.last[k].allFinite() && p.joints[k].allFinite()) d.push_back((t.last[k] - p.joints[k]).norm());
  if (d.empty()) return std::numeric_limits<double>::infinity();
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

// Lowest-total-distance one-to-one matching of persons to tracks (exhaustive for small sizes, greedy
// otherwise); pairs further apart than `gate` metres are not matched. Returns track index per person (-1 new).
std::vector<int> match_tracks(const std::vector<Track>& tracks, const std::vector<FramePerson>& persons, double gate) {
  const int T = static_cast<int>(tracks.size()), N = static_cast<int>(persons.size());
  std::vector<std::vector<double>> d(N, std::vector<double>(T));
  for (int i = 0; i < N; ++i)
    for (int t = 0; t < T; ++t) {
      d[i][t] = track_distance(tracks[t], persons[i]);
      if (!(d[i][t] <= gate)) d[i][t] = std::numeric_limits<double>::infinity();
    }
  std::vector<int> best(N, -1);
  if (N <= 6 && T <= 6) {
    // Enumerate injective partial maps person -> track (or new) by DFS.
    double best_cost = std::numeric_limits<double>::infinity();
    int best_matched = -1;
    std::vector<int> cur(N, -1);
    std::vector<bool> used(T, false);
    const double kNew = 1e6;
    std::function<void(int, double, int)> dfs = [&](int i, double cost, int matched) {
      if (i == N) {
        if (matched > best_matched || (matched == best_matched && cost < best_cost)) {
          best_cost = cost;
          best_matched = matched;
          best = cur;
        }
        return;
      }
      cur[i] = -1;
      dfs(i + 1, cost + kNew, matched);
      for (int t = 0; t < T; ++t)
        if (!used[t] && std::isfinite(d[i][t])) {
          used[t] = true;
          cur[i] = t;
          dfs(i + 1, cost + d[i][t], matched + 1);
          used[t] = false;
          cur[i] = -1;
        }
    };
    dfs(0, 0, 0);
    return best;
  }
  std::vector<bool> used(T, false), done(N, false);
  while (true) {
    double b = std::numeric_limits<double>::infinity();
    int bi = -1, bt = -1;
    for (int i = 0; i < N; ++i)
      for (int t = 0; t < T; ++t)
        if (!done[i] && !used[t] && d[i][t] < b) {
          b = d[i][t];
          bi = i;
          bt = t;
        }
    if (bi < 0) break;
    best[bi] = bt;
    done[bi] = used[bt] = true;
  }
  return best;
}

}  // namespace

std::vector<int> match_cameras(const std::vector<std::string>& cams, const std::vector<std::string>& views) {
  const auto fail = [&](const std::string& why) {
    SF_THROW("cannot match the calibration's cameras [{}] to the 2D keypoint views [{}]: {}", join(cams), join(views), why);
  };
  if (cams.size() != views.size())
    fail(fmt::format("{} cameras but {} views (a camera folder may be missing)", cams.size(), views.size()));
  std::vector<int> m(cams.size(), -1);
  bool exact = true;
  for (size_t c = 0; c < cams.size() && exact; ++c) {
    auto it = std::find(views.begin(), views.end(), cams[c]);
    if (it == views.end()) exact = false;
    else m[c] = static_cast<int>(it - views.begin());
  }
  if (exact) return m;
  std::map<long, int> by_number;
  bool numbers = true;
  for (size_t v = 0; v < views.size(); ++v) {
    const long n = last_number(views[v]);
    if (n < 0 || by_number.count(n)) numbers = false;
    by_number[n] = static_cast<int>(v);
  }
  std::vector<bool> taken(views.size(), false);
  for (size_t c = 0; c < cams.size() && numbers; ++c) {
    const long n = last_number(cams[c]);
    auto it = by_number.find(n);
    if (n < 0 || it == by_number.end() || taken[it->second]) {
      numbers = false;
      break;
    }
    m[c] = it->second;
    taken[it->second] = true;
  }
  if (numbers) return m;
  log_warn(fmt::format("camera names [{}] and view names [{}] do not match; pairing them in order", join(cams), join(views)));
  std::iota(m.begin(), m.end(), 0);
  return m;
}

namespace {

// The observations of frame f: the keypoints that hold it and its index in them. Called with f = 0, 1, 2, ...
using FrameSource = std::function<std::pair<const MultiViewKeypoints2D*, int64_t>(int64_t f)>;

// One pass over the frames: person selection, tracking, and the triangulation of every output person's keypoints
// in the frame, so that no frame is needed twice (a long capture is read once, a block at a time). `input` is the
// capture's header (sizes, names); `source` gives the frames.
TriangulationResult triangulate_frames(const std::vector<Camera>& cameras, const MultiViewKeypoints2D& input,
                                       const FrameSource& source, const TriangulationOptions& options,
                                       const PersonSelectionOptions& sel, bool progress) {
  SF_THROW_IF(cameras.empty(), "triangulation: no cameras");
  std::vector<std::string> cam_names;
  for (const auto& c : cameras) {
    c.validate("calibration");
    cam_names.push_back(c.name);
  }
  const std::vector<int> view_of = match_cameras(cam_names, input.camera_names);
  const int C = static_cast<int>(cameras.size());
  const int64_t F = input.frames, K = input.num_keypoints;

  const auto t0 = std::chrono::steady_clock::now();
  // With undistortion, a frame's observations are undistorted into a one-frame buffer [C, 1, P, K, 3]: memory
  // stays one frame whatever the length (docs/memory.md).
  MultiViewKeypoints2D undistorted;
  if (options.undistort) {
    undistorted.resize(input.cameras(), 1, input.persons, K);
    undistorted.camera_names = input.camera_names;
    undistorted.layout = input.layout;
    undistorted.fps = input.fps;
  }
  auto frame_view = [&](int64_t f) -> std::pair<const MultiViewKeypoints2D*, int64_t> {
    const auto [src, sf] = source(f);
    if (!options.undistort) return {src, sf};
    for (int64_t v = 0; v < input.cameras(); ++v) {
      std::copy(src->at(v, sf, 0, 0), src->at(v, sf, 0, 0) + input.persons * K * 3, undistorted.at(v, 0, 0, 0));
      for (int64_t p = 0; p < input.persons; ++p) undistorted.person_id(v, 0, p) = src->person_id(v, sf, p);
    }
    for (int c = 0; c < C; ++c) {
      if (!cameras[c].has_distortion()) continue;
      for (int64_t p = 0; p < input.persons; ++p)
        for (int64_t k = 0; k < K; ++k) {
          float* o = undistorted.at(view_of[c], 0, p, k);
          if (!(o[2] > 0.f)) continue;
          const Eigen::Vector2d u = cameras[c].undistort_pixel(Eigen::Vector2d(o[0], o[1]));
          if (!u.allFinite()) {
            o[0] = o[1] = std::numeric_limits<float>::quiet_NaN();
            o[2] = 0.f;
            continue;
          }
          o[0] = static_cast<float>(u.x());
          o[1] = static_cast<float>(u.y());
        }
    }
    return {&undistorted, 0};
  };

  const PointTriangulator tri(cameras, options);
  TriangulationResult res;
  const int max_out = sel.max_persons;  // 0: every track
  PersonSelectionOptions find_all = sel;
  find_all.max_persons = input.persons > 1 ? 0 : 1;  // find everyone, then keep the tracked first max_out
  // Output person n is track n: its arrays are made when the track first appears (missing before).
  auto add_output = [&] {
    Keypoints3D out;
    out.layout = input.layout;
    out.fps = input.fps;
    out.frames = F;
    out.num_keypoints = K;
    out.keypoints.assign(static_cast<size_t>(F * K * 3), std::numeric_limits<float>::quiet_NaN());
    out.confidence.assign(static_cast<size_t>(F * K), 0.f);
    out.reprojection_error.assign(static_cast<size_t>(F * K), std::numeric_limits<float>::quiet_NaN());
    out.views_used.assign(static_cast<size_t>(F * K), 0);
    out.camera_names = cam_names;
    res.persons.push_back(std::move(out));
    res.selection.emplace_back(static_cast<size_t>(C * F), -1);
  };

  std::vector<Track> tracks;
  std::vector<QuantileHistogram> errors(C);
  std::vector<double> error_sums(C, 0.0);
  res.summary.cameras.resize(C);
  for (int c = 0; c < C; ++c) res.summary.cameras[c].name = cameras[c].name;
  std::vector<float> obs(static_cast<size_t>(C * 3));
  double err_sum = 0;
  std::unique_ptr<Progress> bar;
  if (progress) bar = std::make_unique<Progress>("triangulate", F, "frames");
  for (int64_t f = 0; f < F; ++f) {
    const auto [kp, kf] = frame_view(f);
    std::vector<FramePerson> persons = select_persons(*kp, kf, tri, view_of, find_all);
    // One detection per view: there is only one person to follow, whatever its distance to the last frame.
    std::vector<int> match = find_all.max_persons == 1 && !tracks.empty()
                                 ? std::vector<int>(persons.size(), 0)
                                 : match_tracks(tracks, persons, 1.0);
    for (size_t i = 0; i < persons.size(); ++i) {
      int t = match[i];
      if (t < 0) {
        tracks.push_back({});
        t = static_cast<int>(tracks.size()) - 1;
      }
      for (int64_t k = 0; k < static_cast<int64_t>(persons[i].joints.size()); ++k) {
        if (tracks[t].last.empty()) tracks[t].last.assign(K, Eigen::Vector3d::Constant(kNaN));
        if (persons[i].joints[k].allFinite()) tracks[t].last[k] = persons[i].joints[k];
      }
      if (max_out != 0 && t >= max_out) continue;
      while (static_cast<int>(res.persons.size()) <= t) add_output();
      for (int c = 0; c < C; ++c) res.selection[t][c * F + f] = persons[i].slot[c];
    }
    // The output persons' keypoints in this frame (a person no view holds in it stays missing).
    for (size_t n = 0; n < res.persons.size(); ++n) {
      const std::vector<int32_t>& slots = res.selection[n];
      bool seen = false;
      for (int c = 0; c < C; ++c) seen = seen || slots[c * F + f] >= 0;
      if (!seen) continue;
      Keypoints3D& out = res.persons[n];
      for (int64_t k = 0; k < K; ++k) {
        for (int c = 0; c < C; ++c) {
          const int s = slots[c * F + f];
          float* o = obs.data() + 3 * c;
          if (s < 0) {
            o[0] = o[1] = std::numeric_limits<float>::quiet_NaN();
            o[2] = 0.f;
          } else {
            const float* src = kp->at(view_of[c], kf, s, k);
            o[0] = src[0];
            o[1] = src[1];
            o[2] = src[2];
          }
        }
        const PointEstimate e = tri.triangulate(obs.data(), 3);
        for (int c = 0; c < C; ++c) {
          if (!(e.usable >> c & 1)) continue;
          auto& st = res.summary.cameras[c];
          ++st.usable;
          if (e.valid && (e.views >> c & 1)) {
            ++st.used;
            const float err = static_cast<float>(tri.view_error(obs.data(), 3, c, e.X));
            errors[c].add(err);
            error_sums[c] += err;
          } else {
            ++st.dropped;
          }
        }
        if (!e.valid) continue;
        ++res.summary.points_valid;
        err_sum += e.error_px;
        const size_t i = static_cast<size_t>(f * K + k);
        for (int d = 0; d < 3; ++d) out.keypoints[3 * i + d] = static_cast<float>(e.X[d]);
        out.confidence[i] = static_cast<float>(e.confidence);
        out.reprojection_error[i] = static_cast<float>(e.error_px);
        out.views_used[i] = static_cast<int32_t>(e.views);
      }
    }
    if (bar) bar->advance(1, fmt::format("{} persons", persons.size()));
  }
  if (bar) bar->finish();
  // Outputs asked for but never seen: all missing.
  if (max_out != 0)
    while (static_cast<int>(res.persons.size()) < max_out) add_output();

  const int n_out = static_cast<int>(res.persons.size());
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  auto& s = res.summary;
  s.frames = F;
  s.persons = n_out;
  s.keypoints = K;
  s.points = n_out * F * K;
  s.mean_error_px = s.points_valid ? err_sum / s.points_valid : kNaN;
  s.seconds = secs;
  s.keypoints_per_second = secs > 0 ? s.points / secs : 0;
  for (int c = 0; c < C; ++c) {
    auto& st = s.cameras[c];
    st.mean_error_px = st.used == 0 ? kNaN : error_sums[c] / st.used;
    st.p95_error_px = errors[c].quantile(0.95);
  }
  return res;
}

}  // namespace

TriangulationResult triangulate_sequence(const std::vector<Camera>& cameras, const MultiViewKeypoints2D& input,
                                         const TriangulationOptions& options, const PersonSelectionOptions& sel,
                                         bool progress) {
  input.validate("2D keypoints");
  return triangulate_frames(cameras, input, [&](int64_t f) { return std::make_pair(&input, f); }, options, sel,
                            progress);
}

TriangulationResult triangulate_sequence(const std::vector<Camera>& cameras, Keypoints2DBlocks& input,
                                         const TriangulationOptions& options, const PersonSelectionOptions& sel,
                                         bool progress, int64_t block_frames) {
  SF_THROW_IF(block_frames < 1, "triangulation: block of {} frames", block_frames);
  const MultiViewKeypoints2D& header = input.header();
  MultiViewKeypoints2D block;
  int64_t block_first = 0;
  block.frames = 0;
  const FrameSource source = [&](int64_t f) {
    if (f >= block_first + block.frames) {
      block_first += block.frames;
      SF_CHECK(f == block_first);
      input.read(block_first, std::min(block_frames, header.frames - block_first), block);
    }
    return std::make_pair(static_cast<const MultiViewKeypoints2D*>(&block), f - block_first);
  };
  TriangulationResult res = triangulate_frames(cameras, header, source, options, sel, progress);
  input.finish();  // the blocks read are complete only now (a file's CRC)
  return res;
}

std::string format_summary(const TriangulationSummary& s) {
  std::string out = fmt::format("frames {}, persons {}, keypoints {}: {} of {} points triangulated ({:.1f}%), mean "
                                "reprojection error {:.2f} px; {:.0f} keypoints/s\n",
                                s.frames, s.persons, s.keypoints, s.points_valid, s.points,
                                s.points ? 100.0 * s.points_valid / s.points : 0.0, s.mean_error_px,
                                s.keypoints_per_second);
  out += fmt::format("  {:<16} {:>8} {:>8} {:>8} {:>10} {:>10}\n", "camera", "usable", "used", "dropped", "mean px", "p95 px");
  for (const auto& c : s.cameras)
    out += fmt::format("  {:<16} {:>8} {:>8} {:>8} {:>10.2f} {:>10.2f}\n", c.name, c.usable, c.used, c.dropped,
                       c.mean_error_px, c.p95_error_px);
  return out;
}

}  // namespace skelformer
