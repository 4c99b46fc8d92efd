// Training poses from mocap files (paper Sec. 3.4): AMASS npz sequences and BVH clips (retargeted onto the
// body), split into training and held-out clips (whole clips), with mirrored copies added to the training set.
//
// Every --data path is one *source* (CMU BVH, AIST++ SMPL fits, ...). Batches draw a source by its weight, then
// a frame of it uniformly, so a small source of everyday motion is not drowned out by a large one of dance.
// Quality checks drop failed fits before training: whole clips whose stated fit residual (`fit_loss`, AIST++) is
// above `max_fit_loss` or with too many bad frames, and single frames where a body joint or the root moves
// faster than a body can (a joint flipping by ~180 degrees between two frames is the usual sign of a failed fit).
#pragma once

#include <ATen/Tensor.h>

#include <string>
#include <vector>

#include "skelformer/body/body_model.h"

namespace skelformer {

struct PoseDataOptions {
  double target_fps = 30.0;                  // clips are subsampled to about this rate (120 Hz BVH: every 4th frame)
  bool mirror = true;                        // add the mirrored copy of every training frame
  // Clip names (file stems) or shell patterns ('*', '?', e.g. "*_d03_*" for an AIST++ dancer) held out;
  // empty = default_validation_clips().
  std::vector<std::string> validation_clips;
  int64_t max_validation_frames = 4000;      // evenly subsampled from the held-out clips
  // One weight per data path (the sampling share of its frames; normalised). Empty: proportional to frames.
  std::vector<double> source_weights;
  double max_fit_loss = 5.0;        // clips stating a larger fit_loss are dropped (AIST++: median 1.8)
  double max_joint_speed = 25.0;    // rad/s of a body joint's local rotation; faster frames are dropped
  double max_root_speed = 8.0;      // m/s of the root translation; faster frames are dropped
  double max_bad_frame_share = 0.1; // clips with more bad frames than this are dropped whole
};

struct PoseClip {
  std::string name;      // file stem
  at::Tensor rotations;  // [F, 52, 3, 3] float32 local rotations
  at::Tensor trans;      // [F, 3] float32 metres
  bool has_hands = false;  // false for BVH (CMU has no finger motion)
  double fps = 0.0;
  double fit_loss = 0.0;  // the file's stated fit residual (NaN: none)
  int source = 0;         // index into PoseData::sources
};

struct PoseSource {
  std::string name;       // the data path's file or folder name
  double weight = 0.0;    // normalised sampling share
  int64_t begin = 0, end = 0;  // its frames in PoseData::train (mirrored copies included)
  int64_t clips = 0, held_out_clips = 0;
  std::vector<std::string> dropped_clips;  // whole clips dropped by the quality checks, with the reason
  int64_t dropped_frames = 0;  // single frames dropped from kept clips (not counting the mirrored copies)
};

struct PoseData {
  at::Tensor train;           // [N, 52, 3, 3] float32 (mirrored copies included), grouped by source
  at::Tensor train_has_hands; // [N] bool
  std::vector<PoseClip> validation;  // held-out whole clips (not mirrored), subsampled
  std::vector<std::string> train_clips;
  std::vector<PoseSource> sources;   // empty: one source, uniform over `train`
};

/// CMU clips held out by default (one or two per subject, ~8 % of the frames) and three AIST++ dancers.
std::vector<std::string> default_validation_clips();

/// True when `name` equals one of `patterns` or matches one holding '*' / '?'.
bool clip_matches(const std::string& name, const std::vector<std::string>& patterns);

/// The .bvh / .npz files under a file or folder (recursively), sorted by path; throws Error when it does not exist.
std::vector<std::string> motion_files(const std::string& path);

/// Reads one motion file (.bvh retargeted onto `body`, or AMASS .npz) subsampled to ~target_fps.
PoseClip read_pose_clip(const std::string& path, const BodyModel& body, double target_fps);

/// [F] bool: frames that pass the speed checks. A frame is bad when the step to or from its neighbour turns a
/// body joint (0-21) faster than max_joint_speed or moves the root faster than max_root_speed.
at::Tensor good_frames(const PoseClip& clip, const PoseDataOptions& options);

/// Every .bvh / .npz under the given files or folders (recursively, sorted by path), one source per path, split
/// into training and validation clips, quality-checked (see above; what was dropped is logged and kept in
/// `sources`). Throws Error when nothing is found or source_weights has the wrong length.
PoseData load_pose_data(const std::vector<std::string>& paths, const BodyModel& body, const PoseDataOptions& options);

/// [n] long: training frame indices, a source drawn by weight per sample, then a frame of it uniformly
/// (uniform over `train` when `sources` is empty). Uses the global generator.
at::Tensor draw_training_frames(const PoseData& data, int64_t n);

}  // namespace skelformer
