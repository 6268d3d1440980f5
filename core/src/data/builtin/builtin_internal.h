// Private to the built-in character (core/src/data/builtin/): the rig, the frame description and the
// motion generators that the clip files share. The public API is essgraph/data/builtin.h.
//   rig.cpp     the skeleton, foot calibration on the body, two-bone leg IK, frame -> joint poses
//   feet.cpp    feet on the ground: stance rockers, swing, pelvis height over the feet
//   gait.cpp    walk, run and turns
//   jump.cpp    the standing jump
//   idle.cpp    standing idle
//   builtin.cpp clips sampled and skinned, MakeBuiltinCharacter
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <numbers>
#include <utility>
#include <vector>

#include "essgraph/data/builtin.h"

namespace essgraph::builtin_detail {

using Eigen::Quaterniond;
using Eigen::Vector3d;

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kFps = 30.0;
inline constexpr double kGravity = 9.81;
inline constexpr int kLeft = 0, kRight = 1;
/// +X is the character's left (it faces +Z, Y up).
inline double Side(int side) { return side == kLeft ? 1.0 : -1.0; }
constexpr double Deg(double d) { return d * kPi / 180.0; }

// ------------------------------------------------------------------------------------------------
// Small math helpers.

inline Quaterniond RotX(double a) { return Quaterniond(Eigen::AngleAxisd(a, Vector3d::UnitX())); }
inline Quaterniond RotY(double a) { return Quaterniond(Eigen::AngleAxisd(a, Vector3d::UnitY())); }
inline Quaterniond RotZ(double a) { return Quaterniond(Eigen::AngleAxisd(a, Vector3d::UnitZ())); }
inline Quaterniond RotAxis(double a, const Vector3d& axis) {
  return Quaterniond(Eigen::AngleAxisd(a, axis.normalized()));
}

inline double Clamp01(double x) { return std::clamp(x, 0.0, 1.0); }
inline double Smoothstep(double x) {
  x = Clamp01(x);
  return x * x * (3 - 2 * x);
}
/// 0 -> 1 with zero speed at both ends (a cycloid): the horizontal progress of a swinging foot.
inline double Cycloid(double u) {
  u = Clamp01(u);
  return u - std::sin(2 * kPi * u) / (2 * kPi);
}
/// Smooth minimum (log-sum-exp) with softness k: never above the true minimum.
inline double SoftMin(std::initializer_list<double> values, double k) {
  double m = std::numeric_limits<double>::infinity();
  for (double v : values) m = std::min(m, v);
  double sum = 0;
  for (double v : values) sum += std::exp(-(v - m) / k);
  return m - k * std::log(sum);
}
/// Cubic Hermite between (t0, p0, slope m0) and (t1, p1, slope m1).
inline double Hermite(double t, double t0, double t1, double p0, double m0, double p1, double m1) {
  const double dt = t1 - t0, s = (t - t0) / dt, s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * dt * m0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * dt * m1;
}

// ------------------------------------------------------------------------------------------------
// The rig: skeleton, joint indices, measurements.

struct Rig {
  Skeleton skel;
  int hips = 0, spine = 0, chest = 0, neck = 0, head = 0;
  std::array<int, 2> shoulder{}, upper_arm{}, lower_arm{}, hand{}, upper_leg{}, lower_leg{}, foot{}, toes{};
  double thigh = 0, shin = 0;
  std::array<Vector3d, 2> hip_offset, toe_offset;  ///< hips -> upper leg, foot -> toes (rest)
  std::array<Vector3d, 2> elbow_axis;              ///< hinge of the elbow in the upper arm's frame
  // Measured on the body by CalibrateFeet:
  std::array<double, 2> flat_pitch{};    ///< foot rotation about X that levels the sole (< 0: toes up)
  std::array<double, 2> ankle_height{};  ///< ankle above the ground, foot flat
  double stand_height = 0;               ///< root height when standing with nearly straight legs

  double leg() const { return thigh + shin; }
};

/// Builds the 21-joint skeleton in its A-pose rest (metres, Y up, facing +Z) and the per-joint body
/// radii (joint, end site) that shape the generated body.
Rig MakeRig(std::vector<double>& joint_radius, std::vector<double>& end_radius);

/// Measures the feet on the generated body: the pitch that puts heel and ball at the same height
/// (bisection), and the ankle's height above the sole then. Stance feet are placed with these.
void CalibrateFeet(Rig& rig, const SkinnedMesh& body);

// ------------------------------------------------------------------------------------------------
// One frame: world pelvis, world feet, upper-body angles -> local joint poses (two-bone leg IK).

struct FootPose {
  Vector3d ankle = Vector3d::Zero();           ///< world position of the foot joint
  Quaterniond foot = Quaterniond::Identity();  ///< world rotation of the foot
  Quaterniond toes = Quaterniond::Identity();  ///< world rotation of the toes
};

struct UpperBody {
  double spine_pitch = 0, spine_yaw = 0, spine_roll = 0;
  double chest_pitch = 0, chest_yaw = 0, chest_roll = 0;
  double neck_pitch = 0, neck_yaw = 0, head_pitch = 0, head_yaw = 0, head_roll = 0;
  std::array<double, 2> shrug{}, arm_swing{}, arm_adduct{}, elbow{}, wrist{};
};

struct FrameSpec {
  Vector3d root = Vector3d::Zero();
  Quaterniond root_rot = Quaterniond::Identity();
  std::array<FootPose, 2> feet;
  UpperBody upper;
};
/// Local joint poses of one frame.
std::vector<LocalPose> Solve(const Rig& rig, const FrameSpec& f);

/// Highest root height at which the leg still reaches the ankle with reach * leg length.
double RootHeightLimit(const Rig& rig, int side, const Vector3d& root_xz, const Quaterniond& root_rot,
                       const Vector3d& ankle, double reach);

// ------------------------------------------------------------------------------------------------
// Feet on the ground (feet.cpp).

/// Where and how a foot is planted: ground point under the ankle (foot flat) and heading.
struct Footprint {
  Vector3d ground = Vector3d::Zero();
  double heading = 0;
};

constexpr double kHeelBack = 0.06;  ///< heel contact behind the ankle, m

struct RockerParams {
  double heel_phase = 0.15, toe_phase = 0.5;         ///< stance fractions where the rockers end / start
  double heel_pitch = Deg(20), toe_pitch = Deg(50);  ///< at touchdown (toes up) / at lift-off (heel up)
};

/// Foot during stance at fraction u in [0, 1]: heel rocker (rotating about the ankle, toes coming
/// down), flat, then toe rocker (rotating about the ball, heel rising, toes staying flat).
FootPose StanceFoot(const Rig& rig, int side, const Footprint& fp, double u, const RockerParams& rp);

/// Swinging foot at fraction u in [0, 1] from lift-off a to touchdown b: cycloid progress, a lift
/// of clearance * sin(pi u^skew), rotations slerped, toes relaxing back to the foot's line.
FootPose SwingFoot(const FootPose& a, const FootPose& b, double u, double clearance, double skew);

/// Pelvis height: the nominal bob, softly capped so that planted legs reach their feet (a swinging
/// foot's cap is relaxed mid-swing, so the cap changes smoothly at touchdown and lift-off).
double PelvisHeight(const Rig& rig, double nominal, const Vector3d& root_xz, const Quaterniond& root_rot,
                    const std::array<FootPose, 2>& feet, const std::array<double, 2>& swing_u);

// ------------------------------------------------------------------------------------------------
// Locomotion: walk, run, turns (gait.cpp).

/// Root path on the ground: heading eased from 0 to `turn` over [0, duration] (constant outside),
/// position integrated from speed and heading, origin at t = 0.
class GroundPath {
 public:
  GroundPath(double speed, double turn, double duration);

  double Heading(double t) const;
  /// d heading / dt, rad/s.
  double TurnRate(double t) const;
  Vector3d Position(double t) const;
  double speed() const { return speed_; }

 private:
  static constexpr double kMargin = 4.0;  // seconds of path before 0 and after duration
  static constexpr double kStep = 1.0 / 600.0;
  double speed_, turn_, duration_;
  std::vector<Vector3d> samples_;
  int zero_ = 0;
};

struct GaitParams {
  double speed = 1.3;            ///< m/s
  int cycle_frames = 32;         ///< frames per gait cycle (two steps)
  double duty = 0.6;             ///< stance fraction of each foot (< 0.5: flight phases)
  double plant_phase = 0.45;     ///< the flat foot is under the hip this far into its stance
  double width = 0.085;          ///< foot centre from the path, each side, m
  double clearance = 0.09;       ///< swing lift of the ankle, m
  double clearance_skew = 0.75;  ///< lift profile sin(pi u^skew): peak earlier when < 1
  RockerParams rocker;
  double hips_drop = 0.035;  ///< nominal pelvis below standing, m
  double bob = 0.02;         ///< pelvis bob, m (> 0: highest at mid-stance, < 0: lowest)
  double sway = 0.02;        ///< pelvis shift towards the stance foot, m
  double pelvis_yaw = Deg(5), pelvis_roll = Deg(3);
  double trunk_lean = Deg(3);  ///< forward lean of the trunk
  double chest_yaw = Deg(5);   ///< counter-rotation of the shoulders
  double arm_swing = Deg(18), arm_adduct = Deg(38), elbow = Deg(18), elbow_swing = Deg(10);
  double turn = 0;  ///< heading change over the clip, radians (> 0: left)
};

FrameSpec GaitFrame(const Rig& rig, const GaitParams& g, const GroundPath& path, double t);
GaitParams WalkParams();
GaitParams RunParams();
GaitParams TurnParams(double turn);

// ------------------------------------------------------------------------------------------------
// Jump: stand, crouch, take off, flight, land, recover (jump.cpp).

struct JumpPlan {
  // Timeline, seconds.
  double crouch_start = 0.25, crouch_end = 0.65, heel_rise = 0.68, takeoff = 0.88, landing = 1.36;
  double absorbed = 1.62, recovered = 2.2, end = 2.4;
  double width = 0.1;      ///< feet from the midline
  double distance = 0.64;  ///< feet travel forward, m
  double crouch_depth = 0.22, absorb_depth = 0.17;
  double takeoff_pitch = Deg(35), landing_pitch = Deg(25);  ///< heel up at take-off / touchdown
  double tuck = 0.15;                                       ///< feet pulled up mid-flight, m
  // Derived by Prepare:
  double y_stand = 0, y_takeoff = 0, y_landing = 0, vy0 = 0, z_takeoff = 0.10, z_landing = 0.55;

  double flight() const { return landing - takeoff; }
};

/// Solves the take-off and landing heights (legs at 97.5% reach on raised heels) and the vertical
/// take-off speed that joins them by a ballistic flight.
void PrepareJump(const Rig& rig, JumpPlan& j);
FrameSpec JumpFrame(const Rig& rig, const JumpPlan& j, double t);

// ------------------------------------------------------------------------------------------------
// Idle: standing, breathing, weight shift, looking around (idle.cpp).

inline constexpr double kIdleSeconds = 4.0;
FrameSpec IdleFrame(const Rig& rig, double t);

}  // namespace essgraph::builtin_detail
