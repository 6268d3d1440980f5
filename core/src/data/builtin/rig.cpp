// The built-in rig: skeleton, foot calibration on the body, two-bone leg IK, frame -> local joint poses.
#include <string>

#include "builtin_internal.h"

namespace essgraph::builtin_detail {

namespace {

/// Lowest y over a set of points after rotating them about an origin by q.
double MinYRotated(const std::vector<Vector3d>& pts, const Vector3d& origin, const Quaterniond& q) {
  double m = std::numeric_limits<double>::infinity();
  for (const Vector3d& p : pts) m = std::min(m, (q * (p - origin)).y());
  return m;
}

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

}  // namespace

constexpr double kArmDown = Deg(45);  // A-pose: upper arms 45 degrees below horizontal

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

/// Measures the feet on the generated body: the pitch that puts heel and ball at the same height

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

}  // namespace essgraph::builtin_detail
