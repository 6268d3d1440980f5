#include <algorithm>
#include <cmath>
#include <sstream>

#include "essgraph/synth/plan_report.h"

namespace essgraph {

std::string PlanSvg(const Dataset& ds, const BuiltGraph& g, const SynthesisIndex& idx, const Plan& plan,
                    const PathConstraint* path) {
  std::vector<std::uint32_t> clips;
  const auto traj = PlanRootTrajectory(g, idx, plan, &clips);
  Eigen::Vector2d lo(1e30, 1e30), hi(-1e30, -1e30);
  for (const auto& p : traj) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  if (path)
    for (const auto& p : path->points)
      lo = lo.cwiseMin(Eigen::Vector2d(p.x(), p.z())), hi = hi.cwiseMax(Eigen::Vector2d(p.x(), p.z()));
  lo -= Eigen::Vector2d::Constant(0.5);
  hi += Eigen::Vector2d::Constant(0.5);
  const double px = 640.0 / std::max(hi.x() - lo.x(), hi.y() - lo.y());
  const int w = static_cast<int>((hi.x() - lo.x()) * px) + 240, h = static_cast<int>((hi.y() - lo.y()) * px) + 70;
  auto X = [&](double x) { return 20 + (x - lo.x()) * px; };
  auto Y = [&](double z) { return 50 + (z - lo.y()) * px; };
  static const char* kColours[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728",
                                   "#9467bd", "#8c564b", "#e377c2", "#17becf"};
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << h
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s.precision(3);
  s << "<text x=\"20\" y=\"20\" font-size=\"14\">" << ds.name << ": " << plan.frames << " frames, cost " << plan.cost
    << ", path error mean " << plan.path_error_mean_m << " m / max " << plan.path_error_max_m << " m"
    << (plan.optimal ? " (optimal)" : " (best within budget)") << "</text>\n";
  s << "<text x=\"20\" y=\"36\" fill=\"#666\">seen from above: x right, z down, grid 1 m; grey: requested path; dots: "
       "transitions</text>\n";
  s.precision(1);
  for (double gx = std::ceil(lo.x()); gx <= hi.x(); gx += 1)
    s << "<line x1=\"" << X(gx) << "\" y1=\"" << Y(lo.y()) << "\" x2=\"" << X(gx) << "\" y2=\"" << Y(hi.y())
      << "\" stroke=\"#eee\"/>\n";
  for (double gz = std::ceil(lo.y()); gz <= hi.y(); gz += 1)
    s << "<line x1=\"" << X(lo.x()) << "\" y1=\"" << Y(gz) << "\" x2=\"" << X(hi.x()) << "\" y2=\"" << Y(gz)
      << "\" stroke=\"#eee\"/>\n";
  if (path) {
    s << "<polyline fill=\"none\" stroke=\"#bbb\" stroke-width=\"8\" stroke-linejoin=\"round\" points=\"";
    for (const auto& p : path->points) s << X(p.x()) << ',' << Y(p.z()) << ' ';
    s << "\"/>\n";
    for (const BehaviourInterval& b : path->behaviours) {
      const Eigen::Vector2d m = path->point_at(0.5 * (b.from_m + b.to_m));
      s << "<text x=\"" << X(m.x()) + 8 << "\" y=\"" << Y(m.y()) - 8 << "\" fill=\"#555\">" << b.label << " "
        << b.from_m << "-" << b.to_m << " m</text>\n";
    }
  }
  for (std::size_t k = 1; k < traj.size(); ++k)
    s << "<line x1=\"" << X(traj[k - 1].x()) << "\" y1=\"" << Y(traj[k - 1].y()) << "\" x2=\"" << X(traj[k].x())
      << "\" y2=\"" << Y(traj[k].y()) << "\" stroke=\"" << kColours[clips[k] % 8] << "\" stroke-width=\"2.5\"/>\n";
  for (const PlanSegment& seg : plan.segments)
    if (seg.kind == StepKind::kTransition && seg.start_index < traj.size())
      s << "<circle cx=\"" << X(traj[seg.start_index].x()) << "\" cy=\"" << Y(traj[seg.start_index].y())
        << "\" r=\"3.5\" fill=\"black\"/>\n";
  for (std::size_t c = 0; c < ds.clips.size(); ++c)
    s << "<rect x=\"" << w - 200 << "\" y=\"" << 50 + 18 * c << "\" width=\"12\" height=\"12\" fill=\""
      << kColours[c % 8] << "\"/><text x=\"" << w - 182 << "\" y=\"" << 60 + 18 * c << "\">" << ds.clips[c].name
      << "</text>\n";
  s << "</svg>\n";
  return s.str();
}

}  // namespace essgraph
