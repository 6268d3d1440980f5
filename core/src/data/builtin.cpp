// The built-in character: skeleton, generated body, procedural clips. See builtin.h.
#include "essgraph/data/builtin.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <initializer_list>
#include <limits>
#include <memory>
#include <numbers>
#include <utility>

namespace essgraph {
namespace {

using Eigen::Quaterniond;
using Eigen::Vector3d;

constexpr double kPi = std::numbers::pi;
constexpr double kFps = 30.0;
constexpr double kGravity = 9.81;
constexpr int kLeft = 0, kRight = 1;
/// +X is the character's left (it faces +Z, Y up).
double Side(int side) { return side == kLeft ? 1.0 : -1.0; }
constexpr double Deg(double d) { return d * kPi / 180.0; }

// ------------------------------------------------------------------------------------------------
// Small math helpers.

Quaterniond RotX(double a) { return Quaterniond(Eigen::AngleAxisd(a, Vector3d::UnitX())); }
Quaterniond RotY(double a) { return Quaterniond(Eigen::AngleAxisd(a, Vector3d::UnitY())); }
Quaterniond RotZ(double a) { return Quaterniond(Eigen::AngleAxisd(a, Vector3d::UnitZ())); }
Quaterniond RotAxis(double a, const Vector3d& axis) { return Quaterniond(Eigen::AngleAxisd(a, axis.normalized())); }

double Clamp01(double x) { return std::clamp(x, 0.0, 1.0); }
double Smoothstep(double x) {
  x = Clamp01(x);
  return x * x * (3 - 2 * x);
}
/// 0 -> 1 with zero speed at both ends (a cycloid): the horizontal progress of a swinging foot.
double Cycloid(double u) {
  u = Clamp01(u);
  return u - std::sin(2 * kPi * u) / (2 * kPi);
}
/// Smooth minimum (log-sum-exp) with softness k: never above the true minimum.
double SoftMin(std::initializer_list<double> values, double k) {
  double m = std::numeric_limits<double>::infinity();
  for (double v : values) m = std::min(m, v);
  double sum = 0;
  for (double v : values) sum += std::exp(-(v - m) / k);
  return m - k * std::log(sum);
}
/// Cubic Hermite between (t0, p0, slope m0) and (t1, p1, slope m1).
double Hermite(double t, double t0, double t1, double p0, double m0, double p1, double m1) {
  const double dt = t1 - t0, s = (t - t0) / dt, s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * dt * m0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * dt * m1;
}

/// A curve through keys (time, value), eased with smoothstep between consecutive keys (so it is
/// flat at every key): joint-angle and trunk keyframes of the jump.
class Keys {
 public:
  Keys(std::initializer_list<std::pair<double, double>> keys) : keys_(keys) {}
  double operator()(double t) const {
    if (t <= keys_.front().first) return keys_.front().second;
    for (std::size_t i = 0; i + 1 < keys_.size(); ++i)
      if (t < keys_[i + 1].first) {
        const auto [t0, v0] = keys_[i];
        const auto [t1, v1] = keys_[i + 1];
        return v0 + (v1 - v0) * Smoothstep((t - t0) / (t1 - t0));
      }
    return keys_.back().second;
  }

 private:
  std::vector<std::pair<double, double>> keys_;
};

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

constexpr double kArmDown = Deg(45);  // A-pose: upper arms 45 degrees below horizontal

/// Builds the 21-joint skeleton in its A-pose rest (metres, Y up, facing +Z) and the per-joint body
/// radii (joint, end site) that shape the generated body.
Rig MakeRig(std::vector<double>& joint_radius, std::vector<double>& end_radius) {
  Rig r;
  auto add = [&](const std::string& name, int parent, const Vector3d& offset, double radius,
                 const Vector3d& end_site = Vector3d::Zero(), double end_r = 0.0) {
    Joint j;
    j.name = name;
    j.parent = parent;
    j.offset = offset;
    j.end_site = end_site;
    r.skel.joints.push_back(j);
    joint_radius.push_back(radius);
    end_radius.push_back(end_r);
    return static_cast<int>(r.skel.joints.size()) - 1;
  };
  r.hips = add("Hips", -1, {0, 1.02, 0}, 0.105);
  r.spine = add("Spine", r.hips, {0, 0.09, -0.01}, 0.095);
  r.chest = add("Chest", r.spine, {0, 0.15, 0.0}, 0.11);
  r.neck = add("Neck", r.chest, {0, 0.19, 0.01}, 0.05);
  r.head = add("Head", r.neck, {0, 0.09, 0.01}, 0.07, {0, 0.23, 0}, 0.095);
  const double c = std::cos(kArmDown), s = std::sin(kArmDown);
  for (int side : {kLeft, kRight}) {
    const double x = Side(side);
    const std::string lr = side == kLeft ? "Left" : "Right";
    r.shoulder[side] = add(lr + "Shoulder", r.chest, {x * 0.03, 0.16, 0}, 0.058);
    r.upper_arm[side] = add(lr + "UpperArm", r.shoulder[side], {x * 0.14, 0, 0}, 0.048);
    r.lower_arm[side] = add(lr + "LowerArm", r.upper_arm[side], Vector3d(x * c, -s, 0) * 0.28, 0.038);
    r.hand[side] =
        add(lr + "Hand", r.lower_arm[side], Vector3d(x * c, -s, 0) * 0.25, 0.03, Vector3d(x * c, -s, 0) * 0.17, 0.027);
    // Flexion turns the forearm towards +Z: axis = rest direction x Z.
    r.elbow_axis[side] = Vector3d(x * c, -s, 0).cross(Vector3d::UnitZ()).normalized();
  }
  for (int side : {kLeft, kRight}) {
    const double x = Side(side);
    const std::string lr = side == kLeft ? "Left" : "Right";
    r.upper_leg[side] = add(lr + "UpperLeg", r.hips, {x * 0.09, -0.07, 0}, 0.078);
    r.lower_leg[side] = add(lr + "LowerLeg", r.upper_leg[side], {0, -0.45, 0}, 0.052);
    r.foot[side] = add(lr + "Foot", r.lower_leg[side], {0, -0.43, 0}, 0.04);
    r.toes[side] = add(lr + "Toes", r.foot[side], {0, -0.04, 0.13}, 0.03, {0, -0.005, 0.06}, 0.024);
    r.hip_offset[side] = r.skel.joints[r.upper_leg[side]].offset;
    r.toe_offset[side] = r.skel.joints[r.toes[side]].offset;
  }
  r.thigh = r.skel.joints[r.lower_leg[kLeft]].offset.norm();
  r.shin = r.skel.joints[r.foot[kLeft]].offset.norm();
  return r;
}

/// Lowest y over a set of points after rotating them about an origin by q.
double MinYRotated(const std::vector<Vector3d>& pts, const Vector3d& origin, const Quaterniond& q) {
  double m = std::numeric_limits<double>::infinity();
  for (const Vector3d& p : pts) m = std::min(m, (q * (p - origin)).y());
  return m;
}

/// Measures the feet on the generated body: the pitch that puts heel and ball at the same height
/// (bisection), and the ankle's height above the sole then. Stance feet are placed with these.
void CalibrateFeet(Rig& rig, const SkinnedMesh& body) {
  const std::vector<Eigen::Isometry3d> rest = RestPoseGlobals(rig.skel);
  for (int side : {kLeft, kRight}) {
    const Vector3d ankle = rest[rig.foot[side]].translation();
    std::vector<Vector3d> all, rear, front;
    for (Eigen::Index v = 0; v < body.rest.rows(); ++v) {
      float w = 0;
      for (int k = 0; k < SkinnedMesh::kMaxInfluences; ++k) {
        const int b = body.influence_bone[v][k];
        if (b == rig.foot[side] || b == rig.toes[side]) w += body.influence_weight[v][k];
      }
      if (w < 0.5f) continue;
      const Vector3d p = body.rest.row(v).transpose();
      all.push_back(p);
      if (p.z() < ankle.z()) rear.push_back(p);
      if (p.z() > ankle.z() + rig.toe_offset[side].z() - 0.02) front.push_back(p);
    }
    // g(pitch) = heel height - ball height; positive at rest (the sole slopes down to the toes).
    auto g = [&](double pitch) {
      const Quaterniond q = RotX(pitch);
      return MinYRotated(rear, ankle, q) - MinYRotated(front, ankle, q);
    };
    double lo = Deg(-40), hi = Deg(10);
    for (int it = 0; it < 50; ++it) {
      const double mid = 0.5 * (lo + hi);
      (g(mid) > 0 ? hi : lo) = mid;
    }
    rig.flat_pitch[side] = 0.5 * (lo + hi);
    rig.ankle_height[side] = -MinYRotated(all, ankle, RotX(rig.flat_pitch[side]));
  }
  const double ankle = 0.5 * (rig.ankle_height[kLeft] + rig.ankle_height[kRight]);
  rig.stand_height = ankle + 0.998 * rig.leg() - rig.hip_offset[kLeft].y();
}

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

/// Two-bone IK: world rotations of thigh and shin putting the ankle at target (or as close as the
/// leg reaches), the knee bending towards pole. Rest legs point down -Y with the knee hinge on X.
std::pair<Quaterniond, Quaterniond> LegIk(const Rig& rig, const Vector3d& hip, const Vector3d& target,
                                          const Vector3d& pole) {
  const double l1 = rig.thigh, l2 = rig.shin;
  Vector3d d = target - hip;
  double len = d.norm();
  const Vector3d dir = len > 1e-9 ? Vector3d(d / len) : Vector3d(-Vector3d::UnitY());
  len = std::clamp(len, std::abs(l1 - l2) + 1e-4, (l1 + l2) * 0.99999);
  Vector3d side = pole - dir * dir.dot(pole);
  side = side.norm() > 1e-9 ? Vector3d(side.normalized()) : Vector3d(dir.unitOrthogonal());
  const double cos_a = std::clamp((l1 * l1 + len * len - l2 * l2) / (2 * l1 * len), -1.0, 1.0);
  const double a = std::acos(cos_a);
  const Vector3d knee = hip + l1 * (std::cos(a) * dir + std::sin(a) * side);
  const Vector3d ankle = hip + len * dir;
  const Vector3d y_thigh = (hip - knee).normalized(), y_shin = (knee - ankle).normalized();
  const Vector3d x_axis = y_thigh.cross(side).normalized();  // knee hinge, +X at rest
  auto frame = [&](const Vector3d& y) {
    Eigen::Matrix3d m;
    m.col(0) = x_axis;
    m.col(1) = y;
    m.col(2) = x_axis.cross(y);
    return Quaterniond(m).normalized();
  };
  return {frame(y_thigh), frame(y_shin)};
}

/// Local joint poses of one frame.
std::vector<LocalPose> Solve(const Rig& rig, const FrameSpec& f) {
  std::vector<LocalPose> local(rig.skel.size());
  for (std::uint32_t j = 0; j < rig.skel.size(); ++j) local[j].translation = rig.skel.joints[j].offset;
  local[rig.hips].translation = f.root;
  local[rig.hips].rotation = f.root_rot;
  const UpperBody& u = f.upper;
  local[rig.spine].rotation = RotY(u.spine_yaw) * RotX(u.spine_pitch) * RotZ(u.spine_roll);
  local[rig.chest].rotation = RotY(u.chest_yaw) * RotX(u.chest_pitch) * RotZ(u.chest_roll);
  local[rig.neck].rotation = RotY(u.neck_yaw) * RotX(u.neck_pitch);
  local[rig.head].rotation = RotY(u.head_yaw) * RotX(u.head_pitch) * RotZ(u.head_roll);
  for (int side : {kLeft, kRight}) {
    const double x = Side(side);
    local[rig.shoulder[side]].rotation = RotZ(x * u.shrug[side]);
    local[rig.upper_arm[side]].rotation = RotX(u.arm_swing[side]) * RotZ(-x * u.arm_adduct[side]);
    local[rig.lower_arm[side]].rotation = RotAxis(u.elbow[side], rig.elbow_axis[side]);
    local[rig.hand[side]].rotation = RotAxis(u.wrist[side], rig.elbow_axis[side]);

    const FootPose& fp = f.feet[side];
    const Vector3d hip = f.root + f.root_rot * rig.hip_offset[side];
    const Vector3d pole = fp.foot * Vector3d::UnitZ();
    const auto [thigh, shin] = LegIk(rig, hip, fp.ankle, Vector3d(pole.x(), 0, pole.z()));
    local[rig.upper_leg[side]].rotation = (f.root_rot.conjugate() * thigh).normalized();
    local[rig.lower_leg[side]].rotation = (thigh.conjugate() * shin).normalized();
    local[rig.foot[side]].rotation = (shin.conjugate() * fp.foot).normalized();
    local[rig.toes[side]].rotation = (fp.foot.conjugate() * fp.toes).normalized();
  }
  return local;
}

/// Highest root height at which the leg still reaches the ankle with reach * leg length.
double RootHeightLimit(const Rig& rig, int side, const Vector3d& root_xz, const Quaterniond& root_rot,
                       const Vector3d& ankle, double reach) {
  const Vector3d off = root_rot * rig.hip_offset[side];
  const double dx = root_xz.x() + off.x() - ankle.x(), dz = root_xz.z() + off.z() - ankle.z();
  const double r = reach * rig.leg();
  return ankle.y() + std::sqrt(std::max(r * r - dx * dx - dz * dz, 0.0)) - off.y();
}

// ------------------------------------------------------------------------------------------------
// Feet on the ground: stance with heel and toe rockers, swing between footprints.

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
FootPose StanceFoot(const Rig& rig, int side, const Footprint& fp, double u, const RockerParams& rp) {
  const Quaterniond heading = RotY(fp.heading);
  const double flat = rig.flat_pitch[side];
  const Vector3d ankle_flat = fp.ground + Vector3d(0, rig.ankle_height[side], 0);
  FootPose p;
  p.ankle = ankle_flat;
  p.toes = heading * RotX(flat);
  if (rp.heel_phase > 0 && u < rp.heel_phase) {
    // Rotating about the heel's contact point, a little behind the ankle on the ground.
    const double w = 1 - u / rp.heel_phase;
    const Quaterniond tilt = heading * RotX(-rp.heel_pitch * w * w) * heading.conjugate();
    const Vector3d heel = fp.ground + heading * Vector3d(0, 0, -kHeelBack);
    p.ankle = heel + tilt * (ankle_flat - heel);
    p.foot = tilt * heading * RotX(flat);
    p.toes = p.foot;
  } else if (u <= rp.toe_phase) {
    p.foot = heading * RotX(flat);
  } else {
    const double w = (u - rp.toe_phase) / (1 - rp.toe_phase);
    const Quaterniond foot = heading * RotX(flat + rp.toe_pitch * w * w);
    const Vector3d ball = ankle_flat + heading * RotX(flat) * rig.toe_offset[side];
    p.ankle = ball - foot * rig.toe_offset[side];
    p.foot = foot;
  }
  return p;
}

/// Swinging foot at fraction u in [0, 1] from lift-off a to touchdown b: cycloid progress, a lift
/// of clearance * sin(pi u^skew), rotations slerped, toes relaxing back to the foot's line.
FootPose SwingFoot(const FootPose& a, const FootPose& b, double u, double clearance, double skew) {
  const double s = Cycloid(u);
  FootPose p;
  p.ankle = a.ankle + s * (b.ankle - a.ankle);
  p.ankle.y() += clearance * std::sin(kPi * std::pow(Clamp01(u), skew));
  p.foot = a.foot.slerp(s, b.foot).normalized();
  const Quaterniond toes_a = a.foot.conjugate() * a.toes, toes_b = b.foot.conjugate() * b.toes;
  p.toes = (p.foot * toes_a.slerp(Smoothstep(1.5 * u), toes_b)).normalized();
  return p;
}

// ------------------------------------------------------------------------------------------------
// Locomotion: walk, run, turns.

/// Root path on the ground: heading eased from 0 to `turn` over [0, duration] (constant outside),
/// position integrated from speed and heading, origin at t = 0.
class GroundPath {
 public:
  GroundPath(double speed, double turn, double duration) : speed_(speed), turn_(turn), duration_(duration) {
    if (turn_ == 0) return;
    const int n = static_cast<int>(std::ceil((duration_ + 2 * kMargin) / kStep)) + 1;
    samples_.resize(n);
    const int zero = static_cast<int>(std::round(kMargin / kStep));
    samples_[zero] = Vector3d::Zero();
    auto velocity = [&](double t) -> Vector3d {
      return speed_ * Vector3d(std::sin(Heading(t)), 0, std::cos(Heading(t)));
    };
    for (int i = zero + 1; i < n; ++i) {
      const double t = (i - zero) * kStep;
      samples_[i] = samples_[i - 1] + kStep * velocity(t - 0.5 * kStep);  // midpoint rule
    }
    for (int i = zero - 1; i >= 0; --i) {
      const double t = (i - zero) * kStep;
      samples_[i] = samples_[i + 1] - kStep * velocity(t + 0.5 * kStep);
    }
    zero_ = zero;
  }

  double Heading(double t) const { return turn_ == 0 ? 0.0 : turn_ * Smoothstep(t / duration_); }
  /// d heading / dt, rad/s.
  double TurnRate(double t) const {
    if (turn_ == 0 || t <= 0 || t >= duration_) return 0;
    const double u = t / duration_;
    return turn_ * 6 * u * (1 - u) / duration_;
  }
  Vector3d Position(double t) const {
    if (turn_ == 0) return Vector3d(0, 0, speed_ * t);
    const double x = t / kStep + zero_;
    const int i = std::clamp(static_cast<int>(std::floor(x)), 0, static_cast<int>(samples_.size()) - 2);
    const double w = x - i;
    return (1 - w) * samples_[i] + w * samples_[i + 1];
  }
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

double CyclePeriod(const GaitParams& g) { return g.cycle_frames / kFps; }

/// The k-th stance of a foot: starts at (k + phase) * T, the flat foot under the hip plant_phase
/// of the way into the stance (the rockers then move the ankle forward).
Footprint GaitFootprint(const GaitParams& g, const GroundPath& path, int side, long k) {
  const double T = CyclePeriod(g);
  const double phase = side == kLeft ? 0.0 : 0.5;
  const double t_mid = (k + phase) * T + g.plant_phase * g.duty * T;
  Footprint fp;
  fp.heading = path.Heading(t_mid);
  fp.ground = path.Position(t_mid) + RotY(fp.heading) * Vector3d(Side(side) * g.width, 0, 0);
  return fp;
}

/// Foot at time t; swing_u is the swing fraction, or -1 in stance.
FootPose GaitFoot(const Rig& rig, const GaitParams& g, const GroundPath& path, int side, double t, double* swing_u) {
  const double T = CyclePeriod(g);
  const double phase = side == kLeft ? 0.0 : 0.5;
  const long k = static_cast<long>(std::floor(t / T - phase));
  const double into = t - (k + phase) * T;  // in [0, T)
  const double stance = g.duty * T;
  if (into < stance) {
    *swing_u = -1;
    return StanceFoot(rig, side, GaitFootprint(g, path, side, k), into / stance, g.rocker);
  }
  const double u = (into - stance) / (T - stance);
  *swing_u = u;
  const FootPose off = StanceFoot(rig, side, GaitFootprint(g, path, side, k), 1.0, g.rocker);
  const FootPose on = StanceFoot(rig, side, GaitFootprint(g, path, side, k + 1), 0.0, g.rocker);
  return SwingFoot(off, on, u, g.clearance, g.clearance_skew);
}

/// Pelvis height: the nominal bob, softly capped so that planted legs reach their feet (a swinging
/// foot's cap is relaxed mid-swing, so the cap changes smoothly at touchdown and lift-off).
double PelvisHeight(const Rig& rig, double nominal, const Vector3d& root_xz, const Quaterniond& root_rot,
                    const std::array<FootPose, 2>& feet, const std::array<double, 2>& swing_u) {
  double cap[2];
  for (int side : {kLeft, kRight}) {
    cap[side] = RootHeightLimit(rig, side, root_xz, root_rot, feet[side].ankle, 0.99);
    if (swing_u[side] >= 0) cap[side] += 0.5 * std::pow(std::sin(kPi * swing_u[side]), 2);
  }
  return SoftMin({nominal, cap[kLeft], cap[kRight]}, 0.008);
}

FrameSpec GaitFrame(const Rig& rig, const GaitParams& g, const GroundPath& path, double t) {
  FrameSpec f;
  const double T = CyclePeriod(g);
  const double phi = t / T;
  const double mid = 0.5 * g.duty;  // left mid-stance phase
  const double c1 = std::cos(2 * kPi * phi), cs = std::cos(2 * kPi * (phi - mid));
  const double heading = path.Heading(t), rate = path.TurnRate(t);
  std::array<double, 2> swing_u{};
  for (int side : {kLeft, kRight}) f.feet[side] = GaitFoot(rig, g, path, side, t, &swing_u[side]);

  // Pelvis: yaw with the stepping leg, list over the stance leg, shift towards it, lean into turns.
  const double yaw = -g.pelvis_yaw * c1;
  const double roll = g.pelvis_roll * cs;
  const double turn_lean = -std::atan(path.speed() * rate / kGravity);
  f.root_rot = (RotY(heading + yaw) * RotZ(roll + turn_lean) * RotX(0.3 * g.trunk_lean)).normalized();
  const Vector3d ground = path.Position(t) + RotY(heading) * Vector3d(g.sway * cs, 0, 0);
  const double nominal = rig.stand_height - g.hips_drop + g.bob * std::cos(4 * kPi * (phi - mid));
  f.root = ground;
  f.root.y() = PelvisHeight(rig, nominal, ground, f.root_rot, f.feet, swing_u);

  // Trunk counter-rotates the pelvis, shoulders turn against the hips, the head stays level and
  // looks a little into the turn.
  UpperBody& u = f.upper;
  const double thorax = g.chest_yaw * c1;
  u.spine_yaw = 0.4 * (thorax - yaw);
  u.chest_yaw = 0.6 * (thorax - yaw);
  u.spine_roll = -0.7 * roll;
  u.chest_roll = -0.3 * roll - 0.3 * turn_lean;
  u.spine_pitch = 0.4 * g.trunk_lean;
  u.chest_pitch = 0.3 * g.trunk_lean;
  u.neck_pitch = -0.4 * g.trunk_lean;
  u.head_pitch = -0.6 * g.trunk_lean;
  u.neck_yaw = -0.5 * thorax;
  u.head_yaw = -0.5 * thorax + std::clamp(0.3 * rate, -Deg(20), Deg(20));
  u.head_roll = -0.5 * turn_lean;
  // Arms swing against the legs: the left arm is back when the left foot strikes (phi = 0).
  for (int side : {kLeft, kRight}) {
    const double swing = (side == kLeft ? 1.0 : -1.0) * g.arm_swing * c1;
    u.arm_swing[side] = swing;
    u.arm_adduct[side] = g.arm_adduct;
    u.elbow[side] = g.elbow - g.elbow_swing * (g.arm_swing > 0 ? swing / g.arm_swing : 0.0);
    u.wrist[side] = Deg(8);
  }
  return f;
}

GaitParams WalkParams() { return GaitParams{}; }

GaitParams RunParams() {
  GaitParams g;
  g.speed = 3.0;
  g.cycle_frames = 21;
  g.duty = 0.35;
  g.width = 0.06;
  g.clearance = 0.2;
  g.clearance_skew = 0.6;
  g.rocker.heel_phase = 0.0;
  g.rocker.heel_pitch = 0.0;
  g.rocker.toe_phase = 0.35;
  g.rocker.toe_pitch = Deg(40);
  g.hips_drop = 0.06;
  g.bob = -0.03;
  g.sway = 0.01;
  g.pelvis_yaw = Deg(8);
  g.pelvis_roll = Deg(4);
  g.trunk_lean = Deg(10);
  g.chest_yaw = Deg(10);
  g.arm_swing = Deg(35);
  g.arm_adduct = Deg(40);
  g.elbow = Deg(85);
  g.elbow_swing = Deg(15);
  return g;
}

GaitParams TurnParams(double turn) {
  GaitParams g;
  g.speed = 1.2;
  g.turn = turn;
  return g;
}

// ------------------------------------------------------------------------------------------------
// Jump: stand, crouch, take off, flight, land, recover.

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

/// Forward tilt of the pelvis during the jump, radians.
double JumpPelvisPitch(const JumpPlan& j, double t) {
  const Keys pitch{{0, 0},
                   {j.crouch_start, 0},
                   {j.crouch_end, Deg(22)},
                   {j.takeoff, Deg(-4)},
                   {j.landing, Deg(2)},
                   {j.absorbed, Deg(18)},
                   {j.recovered, 0},
                   {j.end, 0}};
  return pitch(t);
}
Quaterniond JumpPelvisRot(const JumpPlan& j, double t) { return RotX(JumpPelvisPitch(j, t)); }

/// Forward position of the root: at rest, back a little in the crouch, accelerating to the flight
/// speed at take-off, uniform in flight, stopping over the landed feet.
double JumpRootZ(const JumpPlan& j, double t) {
  const double vz = (j.z_landing - j.z_takeoff) / j.flight();
  if (t <= j.crouch_start) return 0;
  if (t <= j.crouch_end) return Hermite(t, j.crouch_start, j.crouch_end, 0, 0, -0.04, 0);
  if (t <= j.takeoff) return Hermite(t, j.crouch_end, j.takeoff, -0.04, 0, j.z_takeoff, vz);
  if (t <= j.landing) return j.z_takeoff + vz * (t - j.takeoff);
  if (t <= j.absorbed) return Hermite(t, j.landing, j.absorbed, j.z_landing, vz, j.distance, 0);
  return j.distance;
}

/// Root height: crouch, extend to take-off speed, ballistic flight, absorb, recover.
double JumpRootY(const JumpPlan& j, double t) {
  const double ys = j.y_stand;
  const double vy_land = j.vy0 - kGravity * j.flight();
  if (t <= j.crouch_start) return ys;
  if (t <= j.crouch_end) return Hermite(t, j.crouch_start, j.crouch_end, ys, 0, ys - j.crouch_depth, 0);
  if (t <= j.takeoff) return Hermite(t, j.crouch_end, j.takeoff, ys - j.crouch_depth, 0, j.y_takeoff, j.vy0);
  if (t <= j.landing) {
    const double tau = t - j.takeoff;
    return j.y_takeoff + j.vy0 * tau - 0.5 * kGravity * tau * tau;
  }
  if (t <= j.absorbed) return Hermite(t, j.landing, j.absorbed, j.y_landing, vy_land, ys - j.absorb_depth, 0);
  if (t <= j.recovered) return Hermite(t, j.absorbed, j.recovered, ys - j.absorb_depth, 0, ys, 0);
  return ys;
}

/// Ground feet of the jump (before take-off at z = 0, after landing at z = distance).
FootPose JumpGroundFoot(const Rig& rig, const JumpPlan& j, int side, double t) {
  RockerParams rp;
  rp.heel_phase = 0;
  rp.toe_phase = 0;
  Footprint fp;
  fp.ground = Vector3d(Side(side) * j.width, 0, t < j.takeoff ? 0.0 : j.distance);
  double pitch;
  if (t <= j.takeoff)
    pitch = j.takeoff_pitch * Smoothstep((t - j.heel_rise) / (j.takeoff - j.heel_rise));
  else
    pitch = j.landing_pitch * (1 - Smoothstep((t - j.landing) / 0.14));
  rp.toe_pitch = pitch;
  return StanceFoot(rig, side, fp, 1.0, rp);  // u = 1: the toe rocker at `pitch`
}

/// Solves the take-off and landing heights (legs at 97.5% reach on raised heels) and the vertical
/// take-off speed that joins them by a ballistic flight.
void PrepareJump(const Rig& rig, JumpPlan& j) {
  j.y_stand = rig.stand_height - 0.005;
  auto limit = [&](double t, double z) {
    double y = std::numeric_limits<double>::infinity();
    for (int side : {kLeft, kRight})
      y = std::min(y, RootHeightLimit(rig, side, Vector3d(0, 0, z), JumpPelvisRot(j, t),
                                      JumpGroundFoot(rig, j, side, t).ankle, 0.975));
    return y;
  };
  j.y_takeoff = limit(j.takeoff, j.z_takeoff);
  j.y_landing = limit(j.landing, j.z_landing);
  j.vy0 = (j.y_landing - j.y_takeoff) / j.flight() + 0.5 * kGravity * j.flight();
}

FrameSpec JumpFrame(const Rig& rig, const JumpPlan& j, double t) {
  FrameSpec f;
  f.root_rot = JumpPelvisRot(j, t);
  f.root = Vector3d(0, JumpRootY(j, t), JumpRootZ(j, t));
  const bool flying = t > j.takeoff && t < j.landing;
  for (int side : {kLeft, kRight}) {
    if (!flying) {
      f.feet[side] = JumpGroundFoot(rig, j, side, t);
      continue;
    }
    // In flight the feet ride with the hips: the hip-to-ankle vector is eased from its take-off
    // value to its landing value, pulled up (tucked) in between.
    auto hip_at = [&](double tt) -> Vector3d {
      return Vector3d(0, JumpRootY(j, tt), JumpRootZ(j, tt)) + JumpPelvisRot(j, tt) * rig.hip_offset[side];
    };
    const FootPose a = JumpGroundFoot(rig, j, side, j.takeoff), b = JumpGroundFoot(rig, j, side, j.landing);
    const double u = (t - j.takeoff) / j.flight(), s = Smoothstep(u);
    const Vector3d va = a.ankle - hip_at(j.takeoff), vb = b.ankle - hip_at(j.landing);
    f.feet[side].ankle = hip_at(t) + va + s * (vb - va) + j.tuck * std::sin(kPi * u) * Vector3d(0, 1, 0.3);
    f.feet[side].foot = a.foot.slerp(s, b.foot).normalized();
    f.feet[side].toes =
        (f.feet[side].foot * (a.foot.conjugate() * a.toes).slerp(s, b.foot.conjugate() * b.toes)).normalized();
  }
  if (!flying) {
    std::array<double, 2> ground{-1, -1};
    f.root.y() = PelvisHeight(rig, f.root.y(), f.root, f.root_rot, f.feet, ground);
  }
  // Trunk folds in the crouch and the landing; arms swing back, then up through the flight.
  const Keys trunk{{0, 0},
                   {j.crouch_start, 0},
                   {j.crouch_end, Deg(20)},
                   {j.takeoff, Deg(-3)},
                   {j.landing, Deg(5)},
                   {j.absorbed, Deg(15)},
                   {j.recovered, 0},
                   {j.end, 0}};
  const Keys arms{{0, 0},
                  {j.crouch_start, 0},
                  {j.crouch_end, Deg(55)},
                  {j.takeoff + 0.05, Deg(-120)},
                  {j.landing, Deg(-40)},
                  {j.absorbed, Deg(-25)},
                  {j.recovered, 0},
                  {j.end, 0}};
  const Keys elbows{{0, Deg(12)},         {j.crouch_end, Deg(10)}, {j.takeoff, Deg(25)},
                    {j.landing, Deg(30)}, {j.recovered, Deg(12)},  {j.end, Deg(12)}};
  UpperBody& u = f.upper;
  u.spine_pitch = 0.5 * trunk(t);
  u.chest_pitch = 0.5 * trunk(t);
  const double total_pitch = trunk(t) + JumpPelvisPitch(j, t);
  u.neck_pitch = -0.35 * total_pitch;
  u.head_pitch = -0.35 * total_pitch;
  for (int side : {kLeft, kRight}) {
    u.arm_swing[side] = arms(t);
    u.arm_adduct[side] = Deg(36);
    u.elbow[side] = elbows(t);
    u.wrist[side] = Deg(8);
  }
  return f;
}

// ------------------------------------------------------------------------------------------------
// Idle: standing, breathing, weight shift, looking around. Everything periodic in the clip length.

constexpr double kIdleSeconds = 4.0;

FrameSpec IdleFrame(const Rig& rig, double t) {
  FrameSpec f;
  const double w = 2 * kPi * t / kIdleSeconds;  // one weight shift per clip
  const double breath = std::sin(2 * w);        // two breaths per clip
  for (int side : {kLeft, kRight}) {
    Footprint fp;
    fp.heading = Side(side) * Deg(8);  // toes a little out
    fp.ground = Vector3d(Side(side) * 0.1, 0, 0);
    RockerParams rp;
    f.feet[side] = StanceFoot(rig, side, fp, 0.3, rp);  // flat
  }
  const double shift = std::sin(w);
  f.root_rot = (RotY(Deg(3) * std::sin(w + 0.7)) * RotZ(Deg(2.5) * shift)).normalized();
  f.root = Vector3d(0.03 * shift, 0, 0.005 * std::sin(2 * w));
  const double nominal = rig.stand_height - 0.006 + 0.003 * breath;
  const std::array<double, 2> ground{-1, -1};
  f.root.y() = PelvisHeight(rig, nominal, f.root, f.root_rot, f.feet, ground);
  UpperBody& u = f.upper;
  u.spine_roll = -Deg(2) * shift;
  u.chest_roll = -Deg(1) * shift;
  u.spine_yaw = -Deg(2) * std::sin(w + 0.7);
  u.chest_pitch = -Deg(1.5) * breath;
  u.spine_pitch = Deg(1) + Deg(0.5) * breath;
  u.neck_pitch = Deg(1.5) * breath;
  u.head_yaw = Deg(12) * std::sin(w + 1.3);
  u.head_pitch = Deg(3) * std::sin(3 * w) + Deg(2);
  u.head_roll = Deg(1.5) * shift;
  for (int side : {kLeft, kRight}) {
    u.shrug[side] = Deg(1.5) * (breath + 1) * 0.5;
    u.arm_swing[side] = Deg(3) * std::sin(w + (side == kLeft ? 0.0 : 1.0));
    u.arm_adduct[side] = Deg(38) + Deg(2) * breath;
    u.elbow[side] = Deg(14) + Deg(3) * std::sin(w + 2.0);
    u.wrist[side] = Deg(10);
  }
  return f;
}

// ------------------------------------------------------------------------------------------------
// Clips.

struct ClipPlan {
  std::string name;
  std::vector<std::string> labels;
  bool cyclic = false;
  std::uint32_t frames = 0;
  std::function<FrameSpec(double)> frame;  ///< spec at time t (seconds)
};

Motion SampleMotion(const Rig& rig, const ClipPlan& plan) {
  Motion m;
  m.fps = kFps;
  m.num_joints = rig.skel.size();
  m.num_frames = plan.frames;
  m.local.reserve(std::size_t(plan.frames) * m.num_joints);
  for (std::uint32_t k = 0; k < plan.frames; ++k) {
    const std::vector<LocalPose> pose = Solve(rig, plan.frame(k / kFps));
    m.local.insert(m.local.end(), pose.begin(), pose.end());
  }
  return m;
}

Clip SkinClip(const Rig& rig, const SkinnedMesh& body, const ClipPlan& plan, const Motion& motion) {
  Clip c;
  c.name = plan.name;
  c.fps = kFps;
  c.labels = plan.labels;
  c.cyclic = plan.cyclic;
  c.num_vertices = body.topology.num_vertices;
  c.num_frames = motion.num_frames;
  c.positions.resize(std::size_t(c.num_frames) * c.num_vertices * 3);
  for (std::uint32_t f = 0; f < motion.num_frames; ++f) {
    const std::span<const LocalPose> pose(motion.local.data() + std::size_t(f) * motion.num_joints, motion.num_joints);
    const std::vector<Eigen::Isometry3d> skin = SkinningTransforms(rig.skel, pose);
    LinearBlendSkin(body, skin, c.frame(f));
  }
  return c;
}

std::vector<ClipPlan> MakePlans(const Rig& rig) {
  std::vector<ClipPlan> plans;
  auto gait = [&](std::string name, std::vector<std::string> labels, GaitParams g, int cycles, bool cyclic) {
    ClipPlan p;
    p.name = std::move(name);
    p.labels = std::move(labels);
    p.cyclic = cyclic;
    p.frames = static_cast<std::uint32_t>(cycles * g.cycle_frames);
    const auto path = std::make_shared<GroundPath>(g.speed, g.turn, (p.frames - 1) / kFps);
    p.frame = [&rig, g, path](double t) { return GaitFrame(rig, g, *path, t); };
    plans.push_back(std::move(p));
  };
  gait("walk", {"walk", "locomotion"}, WalkParams(), 2, true);
  gait("run", {"run", "locomotion"}, RunParams(), 2, true);
  gait("turn_left", {"turn_left", "turn", "walk"}, TurnParams(Deg(90)), 3, false);
  gait("turn_right", {"turn_right", "turn", "walk"}, TurnParams(Deg(-90)), 3, false);

  auto jump = std::make_shared<JumpPlan>();
  PrepareJump(rig, *jump);
  ClipPlan j;
  j.name = "jump";
  j.labels = {"jump"};
  j.frames = static_cast<std::uint32_t>(std::lround(jump->end * kFps));
  j.frame = [&rig, jump](double t) { return JumpFrame(rig, *jump, t); };
  plans.push_back(std::move(j));

  ClipPlan idle;
  idle.name = "idle";
  idle.labels = {"idle", "stand"};
  idle.cyclic = true;
  idle.frames = static_cast<std::uint32_t>(std::lround(kIdleSeconds * kFps));
  idle.frame = [&rig](double t) { return IdleFrame(rig, t); };
  plans.push_back(std::move(idle));
  return plans;
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// Public API.

int BuiltinCharacter::clip_index(std::string_view name) const {
  for (std::size_t c = 0; c < dataset.clips.size(); ++c)
    if (dataset.clips[c].name == name) return static_cast<int>(c);
  return -1;
}

std::vector<std::string> BuiltinClipNames() { return {"walk", "run", "turn_left", "turn_right", "jump", "idle"}; }

StatusOr<BuiltinCharacter> MakeBuiltinCharacter(const BuiltinOptions& options) {
  std::vector<double> joint_radius, end_radius;
  Rig rig = MakeRig(joint_radius, end_radius);

  BodyOptions body_opt;
  body_opt.target_triangles = options.target_triangles;
  body_opt.stature = 1.75;
  body_opt.joint_radius = joint_radius;
  body_opt.end_radius = end_radius;
  StatusOr<SkinnedMesh> body = GenerateBody(rig.skel, body_opt);
  if (!body.ok()) return body.status().WithContext("built-in character");

  // Feet on y = 0: lift skeleton and body together so the lowest rest vertex is on the ground.
  const double lift = -body->rest.col(1).minCoeff();
  rig.skel.joints[rig.hips].offset.y() += lift;
  body->rest.col(1).array() += lift;
  CalibrateFeet(rig, *body);

  BuiltinCharacter ch;
  ch.dataset.name = "builtin";
  ch.dataset.source = "essgraph built-in character (procedural skeleton, generated body, 6 clips)";
  ch.dataset.source_units = "m";
  ch.dataset.source_up = "y";
  ch.dataset.topology = body->topology;
  for (const ClipPlan& plan : MakePlans(rig)) {
    Motion motion = SampleMotion(rig, plan);
    ch.dataset.clips.push_back(SkinClip(rig, *body, plan, motion));
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();
    if (plan.cyclic) offset = plan.frame(plan.frames / kFps).root - plan.frame(0).root;
    ch.cycle_offsets.push_back(offset);
    ch.motions.push_back(std::move(motion));
  }
  ch.skeleton = rig.skel;
  ch.body = std::move(body).value();
  if (Status st = ValidateDataset(ch.dataset); !st.ok()) return st.WithContext("built-in character");
  return ch;
}

const BuiltinCharacter& GetBuiltinCharacter() {
  static const BuiltinCharacter* const kCharacter = [] {
    StatusOr<BuiltinCharacter> ch = MakeBuiltinCharacter();
    if (!ch.ok()) {
      std::fprintf(stderr, "essgraph: cannot build the built-in character: %s\n", ch.status().ToString().c_str());
      std::abort();
    }
    return new BuiltinCharacter(std::move(ch).value());
  }();
  return *kCharacter;
}

const Dataset& BuiltinDataset() { return GetBuiltinCharacter().dataset; }
const Skeleton& BuiltinSkeleton() { return GetBuiltinCharacter().skeleton; }

const Motion* BuiltinMotion(std::string_view clip) {
  const BuiltinCharacter& ch = GetBuiltinCharacter();
  const int c = ch.clip_index(clip);
  return c < 0 ? nullptr : &ch.motions[c];
}

}  // namespace essgraph
