// BVH (Biovision Hierarchy) motion capture files: parsing, units, root trajectories.
//
// Owner: the mocap/retargeting work (bvh.cpp). Built on essgraph/skeleton.h: a BVH file becomes an
// essgraph::Skeleton (joint offsets) plus an essgraph::Motion (local joint poses per frame).
//
// Conventions:
//  - Lengths stay in the FILE's units after parsing (BvhData::units_to_metres == 1). Call ScaleBvh
//    (e.g. with GuessBvhUnitsToMetres) to convert to metres before handing the data on.
//  - Axes are the file's; every BVH file seen so far (Bandai, CMU) is Y up, which is what essgraph uses.
//  - Rotation channels are composed in the order listed, intrinsic: "Zrotation Xrotation Yrotation"
//    gives R = Rz * Rx * Ry (column vectors, p_parent = T * p_child), as every BVH reader does.
//    Angles are degrees in the file, quaternions in the Motion.
//  - A joint's local translation is its position channels when it has them (missing axes take the
//    OFFSET's value), otherwise its OFFSET.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/data/skeleton.h"

namespace essgraph {

enum class BvhChannel : std::uint8_t { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

/// "Xposition", ..., "Zrotation".
const char* BvhChannelName(BvhChannel c);

/// The channels of one joint, in file order, and where they sit in a motion line.
struct BvhJointChannels {
  std::vector<BvhChannel> channels;
  std::uint32_t first_column = 0;  ///< index of channels[0] in a frame's value list
  bool has_position() const;
  bool has_rotation() const;
};

/// A parsed BVH file.
struct BvhData {
  std::string source;  ///< file path or the source name given to ParseBvhText (for messages)
  /// Joints in file order (parents first). offset / end_site in file units times units_to_metres.
  Skeleton skeleton;
  /// fps = 1 / frame_time; local poses per frame, translations in the same units as the skeleton.
  Motion motion;
  std::vector<BvhJointChannels> channels;  ///< per joint, same indexing as skeleton.joints
  std::uint32_t num_channels = 0;          ///< values per frame line
  double frame_time = 0;                   ///< seconds, as written in "Frame Time:"
  /// Product of the ScaleBvh factors applied so far: 1 = file units, 0.01 = file was cm, now metres.
  double units_to_metres = 1.0;
};

/// Limits of one BVH file, documented in README.md ("Dataset manifests"): at most kMaxBvhFrames frames
/// ('Frames:' above it is refused before anything is allocated, and memory for the frames grows only
/// with the frame lines read), and a 'Frame Time:' between kMinBvhFrameTime and kMaxBvhFrameTime
/// seconds (1 to 10,000 frames per second), so that resampling a short file to a dataset's frame rate
/// cannot multiply it into millions of frames (see also kMaxResampledFrames).
/// Frames times joints is at most kMaxBvhPoses (a pose takes 56 bytes: about 1.1 GB).
inline constexpr std::uint32_t kMaxBvhFrames = 200'000;
inline constexpr std::uint64_t kMaxBvhPoses = 20'000'000;
inline constexpr double kMinBvhFrameTime = 1e-4;
inline constexpr double kMaxBvhFrameTime = 1.0;

/// Parses a BVH file. Errors: NotFound (no file), InvalidArgument (malformed content, with source and
/// line: unexpected token, unknown channel, duplicate joint name, bad frame count or frame time,
/// non-finite value, too few / too many values on a frame line, more frame lines than declared, no frames,
/// the limits above; a UTF-8 byte-order mark at the start is skipped; quoted bytes are escaped),
/// DataLoss (file ends inside the hierarchy or before the declared number of frames).
StatusOr<BvhData> ParseBvhFile(const std::filesystem::path& path);
/// Same, from text already in memory; source_name is used in messages ("source:line: ...").
StatusOr<BvhData> ParseBvhText(std::string_view text, std::string_view source_name);

/// Multiplies every length (offsets, end sites, motion translations) by scale, in place, and
/// records it in units_to_metres. \pre scale > 0.
void ScaleBvh(BvhData& bvh, double scale);

/// Metres per file unit for CMU ASF/AMC-derived skeletons (length unit 1/0.45 inch).
inline constexpr double kCmuUnitsToMetres = 0.0254 / 0.45;

/// Guesses metres per file unit from the skeleton's standing height. The height is the largest
/// vertical (Y) extent of the joints and end sites over the rest pose and up to 16 evenly spaced
/// frames: the rest pose alone is not enough, Bandai's zero-channel rest pose lies along X. The
/// candidates m (1), dm (0.1), cm (0.01), mm (0.001), inch (0.0254) and CMU units (kCmuUnitsToMetres,
/// the unit of every CMU-database BVH) are compared with a 1.7 m human by |log(height * unit / 1.7)|
/// and the nearest wins. Joint heights stop at the head joint or end site, so measured heights are
/// below stature (Bandai 1.37-1.41 m in cm, CMU 131_01 1.43 m and 01_01 1.51 m in CMU units, where
/// dm would say 2.5 m), inside the margins between candidates. Returns 1 for an empty skeleton.
double GuessBvhUnitsToMetres(const BvhData& bvh);

/// Index of the joint that carries the root motion: the first joint (file order) that has position
/// channels and whose position changes over the clip by more than 1e-6 of the skeleton size; if none
/// moves, the first joint with position channels; else joint 0. Bandai dataset-2: Hips (joint_Root
/// stays still); some Bandai dataset-1 clips: joint_Root (it carries a ground track); CMU: the root Hips.
/// \pre the skeleton is not empty.
int FindBvhRootMotionJoint(const BvhData& bvh);

/// Per-frame world position (FK) of a joint, in the data's current units. Empty joint name = the
/// root-motion joint (FindBvhRootMotionJoint). NotFound for an unknown joint name.
StatusOr<std::vector<Eigen::Vector3d>> BvhJointTrajectory(const BvhData& bvh, std::string_view joint = {});

/// Length of a polyline; horizontal_only projects onto the XZ plane (Y up) first.
double PathLength(std::span<const Eigen::Vector3d> points, bool horizontal_only = true);

/// Resamples the motion to target_fps (essgraph::Resample: linear translations, slerp rotations) and
/// updates frame_time. Channels and skeleton are unchanged.
Status ResampleBvh(BvhData& bvh, double target_fps);

}  // namespace essgraph
