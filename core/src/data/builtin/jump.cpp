// The built-in standing jump: stand, crouch, take off, flight, land, recover.
#include "builtin_internal.h"

namespace essgraph::builtin_detail {

namespace {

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

}  // namespace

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

}  // namespace essgraph::builtin_detail
