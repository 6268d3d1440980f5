// The built-in idle: standing, breathing, weight shift, looking around; everything periodic in the clip length.
#include "builtin_internal.h"

namespace essgraph::builtin_detail {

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

}  // namespace essgraph::builtin_detail
