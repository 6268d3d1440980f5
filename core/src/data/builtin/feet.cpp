// Feet on the ground: stance with heel and toe rockers, swing between footprints, the pelvis over them.
#include "builtin_internal.h"

namespace essgraph::builtin_detail {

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

double PelvisHeight(const Rig& rig, double nominal, const Vector3d& root_xz, const Quaterniond& root_rot,
                    const std::array<FootPose, 2>& feet, const std::array<double, 2>& swing_u) {
  double cap[2];
  for (int side : {kLeft, kRight}) {
    cap[side] = RootHeightLimit(rig, side, root_xz, root_rot, feet[side].ankle, 0.99);
    if (swing_u[side] >= 0) cap[side] += 0.5 * std::pow(std::sin(kPi * swing_u[side]), 2);
  }
  return SoftMin({nominal, cap[kLeft], cap[kRight]}, 0.008);
}

}  // namespace essgraph::builtin_detail
