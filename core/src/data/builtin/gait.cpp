// Locomotion of the built-in character: walk, run and turns along a ground path.
#include "builtin_internal.h"

namespace essgraph::builtin_detail {

GroundPath::GroundPath(double speed, double turn, double duration) : speed_(speed), turn_(turn), duration_(duration) {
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

double GroundPath::Heading(double t) const { return turn_ == 0 ? 0.0 : turn_ * Smoothstep(t / duration_); }

double GroundPath::TurnRate(double t) const {
  if (turn_ == 0 || t <= 0 || t >= duration_) return 0;
  const double u = t / duration_;
  return turn_ * 6 * u * (1 - u) / duration_;
}

Vector3d GroundPath::Position(double t) const {
  if (turn_ == 0) return Vector3d(0, 0, speed_ * t);
  const double x = t / kStep + zero_;
  const int i = std::clamp(static_cast<int>(std::floor(x)), 0, static_cast<int>(samples_.size()) - 2);
  const double w = x - i;
  return (1 - w) * samples_[i] + w * samples_[i + 1];
}

namespace {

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

}  // namespace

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

}  // namespace essgraph::builtin_detail
