#include "synth_report.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace essgraph::client {
namespace {

namespace v1 = essgraph::v1;
using nlohmann::json;

struct Point {
  double x = 0, z = 0;
};

json SegmentsJson(const v1::Header& h) {
  json segs = json::array();
  for (const v1::PlanSegment& s : h.segments())
    segs.push_back({{"kind", SegmentKindName(s.kind())},
                    {"clip", s.clip()},
                    {"label", s.label()},
                    {"first_frame", s.first_frame()},
                    {"last_frame", s.last_frame()},
                    {"frames", s.frames()},
                    {"start_index", s.start_index()}});
  return segs;
}

json StreamJson(const SynthOutcome& o) {
  const StreamFigures& s = o.stream;
  return {{"time_to_header_ms", s.time_to_header_ms},
          {"time_to_first_frame_ms", s.time_to_first_frame_ms},
          {"duration_ms", s.duration_ms},
          {"bytes_received", s.bytes_received},
          {"draco_bytes", s.draco_bytes},
          {"frames_received", s.frames_received},
          {"bytes_per_frame", s.frames_received ? double(s.draco_bytes) / s.frames_received : 0.0},
          {"max_quantisation_error_m", s.max_quantisation_error_m}};
}

std::uint32_t PlanFrames(const v1::Header& h) { return h.plan_frames() ? h.plan_frames() : h.frame_count(); }

std::vector<Point> PathPoints(const v1::PathConstraint* path) {
  std::vector<Point> pts;
  if (!path) return pts;
  for (const v1::Vec3& p : path->points()) pts.push_back({p.x(), p.z()});
  for (int i = 0; i + 2 < path->points_xyz().size(); i += 3)
    pts.push_back({path->points_xyz(i), path->points_xyz(i + 2)});
  return pts;
}

/// The horizontal point at arc length s along the polyline (clamped), as PathConstraint::point_at.
Point PointAt(const std::vector<Point>& pts, double s) {
  double acc = 0;
  for (std::size_t i = 1; i < pts.size(); ++i) {
    const double seg = std::hypot(pts[i].x - pts[i - 1].x, pts[i].z - pts[i - 1].z);
    if (seg <= 0) continue;
    if (acc + seg >= s || i + 1 == pts.size()) {
      const double t = std::clamp((s - acc) / seg, 0.0, 1.0);
      return {pts[i - 1].x + t * (pts[i].x - pts[i - 1].x), pts[i - 1].z + t * (pts[i].z - pts[i - 1].z)};
    }
    acc += seg;
  }
  return pts.empty() ? Point{} : pts[0];
}

/// Clip names in the order the plan first shows them (the colour index of each).
std::vector<std::string> ClipOrder(const v1::Header& h) {
  std::vector<std::string> order;
  for (const v1::PlanSegment& s : h.segments())
    if (std::find(order.begin(), order.end(), s.clip()) == order.end()) order.push_back(s.clip());
  return order;
}

/// The colour index of the clip shown at plan index `index` (0 outside every segment).
std::size_t ClipAt(const v1::Header& h, const std::vector<std::string>& order, std::uint64_t index) {
  for (const v1::PlanSegment& s : h.segments())
    if (index >= s.start_index() && index < std::uint64_t(s.start_index()) + s.frames())
      return std::size_t(std::find(order.begin(), order.end(), s.clip()) - order.begin());
  return 0;
}

struct Canvas {
  Point lo{1e30, 1e30}, hi{-1e30, -1e30};
  double px = 1;
  int w = 0, h = 0;
  void include(const Point& p) {
    lo = {std::min(lo.x, p.x), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.z, p.z)};
  }
  void finish() {
    if (lo.x > hi.x) lo = hi = Point{};
    lo = {lo.x - 0.5, lo.z - 0.5};
    hi = {hi.x + 0.5, hi.z + 0.5};
    px = 640.0 / std::max(hi.x - lo.x, hi.z - lo.z);
    w = static_cast<int>((hi.x - lo.x) * px) + 240;
    h = static_cast<int>((hi.z - lo.z) * px) + 70;
  }
  double X(double x) const { return 20 + (x - lo.x) * px; }
  double Y(double z) const { return 50 + (z - lo.z) * px; }
};

constexpr const char* kColours[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728",
                                    "#9467bd", "#8c564b", "#e377c2", "#17becf"};

std::string XmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else if (c == '"')
      out += "&quot;";
    else
      out += c;
  }
  return out;
}

void DrawTitle(std::ostringstream& s, const SynthOutcome& o) {
  const v1::Header& h = o.header;
  s.precision(3);
  s << "<text x=\"20\" y=\"20\" font-size=\"14\">" << XmlEscape(o.dataset) << ": " << PlanFrames(h) << " frames, cost "
    << h.cost() << ", path error mean " << h.path_error_mean_m() << " m / max " << h.path_error_max_m() << " m"
    << (h.optimal() ? " (optimal)" : " (best within budget)") << "</text>\n";
  s << "<text x=\"20\" y=\"36\" fill=\"#666\">seen from above: x right, z down, grid 1 m; grey: requested path; dots: "
       "transitions (streamed by essgraph-client)</text>\n";
  s.precision(1);
}

void DrawGrid(std::ostringstream& s, const Canvas& c) {
  for (double gx = std::ceil(c.lo.x); gx <= c.hi.x; gx += 1)
    s << "<line x1=\"" << c.X(gx) << "\" y1=\"" << c.Y(c.lo.z) << "\" x2=\"" << c.X(gx) << "\" y2=\"" << c.Y(c.hi.z)
      << "\" stroke=\"#eee\"/>\n";
  for (double gz = std::ceil(c.lo.z); gz <= c.hi.z; gz += 1)
    s << "<line x1=\"" << c.X(c.lo.x) << "\" y1=\"" << c.Y(gz) << "\" x2=\"" << c.X(c.hi.x) << "\" y2=\"" << c.Y(gz)
      << "\" stroke=\"#eee\"/>\n";
}

void DrawPath(std::ostringstream& s, const Canvas& c, const std::vector<Point>& pts, const v1::PathConstraint* path) {
  if (pts.empty()) return;
  s << "<polyline fill=\"none\" stroke=\"#bbb\" stroke-width=\"8\" stroke-linejoin=\"round\" points=\"";
  for (const Point& p : pts) s << c.X(p.x) << ',' << c.Y(p.z) << ' ';
  s << "\"/>\n";
  for (const v1::BehaviourInterval& b : path->behaviours()) {
    const Point m = PointAt(pts, 0.5 * (b.from_m() + b.to_m()));
    s << "<text x=\"" << c.X(m.x) + 8 << "\" y=\"" << c.Y(m.z) - 8 << "\" fill=\"#555\">" << XmlEscape(b.label()) << " "
      << b.from_m() << "-" << b.to_m() << " m</text>\n";
  }
}

void DrawTrajectory(std::ostringstream& s, const Canvas& c, const SynthOutcome& o, const std::vector<Point>& traj,
                    const std::vector<std::string>& clips) {
  for (std::size_t k = 1; k < traj.size(); ++k)
    s << "<line x1=\"" << c.X(traj[k - 1].x) << "\" y1=\"" << c.Y(traj[k - 1].z) << "\" x2=\"" << c.X(traj[k].x)
      << "\" y2=\"" << c.Y(traj[k].z) << "\" stroke=\""
      << kColours[ClipAt(o.header, clips, o.trajectory_first_index + k) % 8] << "\" stroke-width=\"2.5\"/>\n";
  for (const v1::PlanSegment& seg : o.header.segments()) {
    if (seg.kind() != v1::SEGMENT_KIND_TRANSITION || seg.start_index() < o.trajectory_first_index) continue;
    const std::size_t k = seg.start_index() - o.trajectory_first_index;
    if (k < traj.size())
      s << "<circle cx=\"" << c.X(traj[k].x) << "\" cy=\"" << c.Y(traj[k].z) << "\" r=\"3.5\" fill=\"black\"/>\n";
  }
}

void DrawLegend(std::ostringstream& s, const Canvas& c, const std::vector<std::string>& clips) {
  for (std::size_t i = 0; i < clips.size(); ++i)
    s << "<rect x=\"" << c.w - 200 << "\" y=\"" << 50 + 18 * i << "\" width=\"12\" height=\"12\" fill=\""
      << kColours[i % 8] << "\"/><text x=\"" << c.w - 182 << "\" y=\"" << 60 + 18 * i << "\">" << XmlEscape(clips[i])
      << "</text>\n";
}

}  // namespace

const char* SegmentKindName(v1::SegmentKind kind) {
  switch (kind) {
    case v1::SEGMENT_KIND_ORIGINAL:
      return "original";
    case v1::SEGMENT_KIND_TRANSITION:
      return "transition";
    default:
      return "unspecified";
  }
}

json ReportJson(const SynthOutcome& o) {
  const v1::Header& h = o.header;
  const std::uint32_t frames = PlanFrames(h);
  json timing = json::array();
  for (double e : h.timing_error_frames()) timing.push_back(e);
  json report = {{"dataset", o.dataset},
                 {"constraint", o.path ? "path" : "poses"},
                 {"frames", frames},
                 {"fps", h.fps()},
                 {"duration_s", h.fps() > 0 ? frames / h.fps() : 0.0},
                 {"first_index", h.first_index()},
                 {"frame_count", h.frame_count()},
                 {"cost", h.cost()},
                 {"cost_absolute", h.cost_absolute()},
                 {"path_error_mean_m", h.path_error_mean_m()},
                 {"path_error_max_m", h.path_error_max_m()},
                 {"path_remaining_m", h.path_remaining_m()},
                 {"label_mismatch_frames", h.label_mismatch_frames()},
                 {"timing_error_frames", timing},
                 {"timing_error_max_frames", h.timing_error_max_frames()},
                 {"optimal", h.optimal()},
                 {"search_ms", h.search_ms()},
                 {"expansions", h.expansions()},
                 {"synthesis_ms", o.stream.frames_ms},
                 {"quantization_bits", h.encoding().quantization_bits()},
                 {"time_to_first_frame_ms", o.stream.time_to_first_frame_ms},
                 {"duration_ms", o.stream.duration_ms},
                 {"bytes_received", o.stream.bytes_received},
                 {"frames_received", o.stream.frames_received},
                 {"stream", StreamJson(o)},
                 {"live", h.live()},
                 {"planned_frames", h.live() ? h.planned_frames() : frames},
                 {"plan_updates", o.plan_updates},
                 {"cut", h.cut()},
                 {"segments", SegmentsJson(h)}};
  if (!o.glb.is_null()) report["glb"] = o.glb;
  return report;
}

std::string TrajectorySvg(const SynthOutcome& o) {
  std::vector<Point> traj;
  for (std::size_t i = 0; i + 1 < o.trajectory_xz.size(); i += 2)
    traj.push_back({o.trajectory_xz[i], o.trajectory_xz[i + 1]});
  const std::vector<Point> path = PathPoints(o.path);
  Canvas c;
  for (const Point& p : traj) c.include(p);
  for (const Point& p : path) c.include(p);
  c.finish();
  const std::vector<std::string> clips = ClipOrder(o.header);
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << c.w << "\" height=\"" << c.h
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  DrawTitle(s, o);
  DrawGrid(s, c);
  DrawPath(s, c, path, o.path);
  DrawTrajectory(s, c, o, traj, clips);
  DrawLegend(s, c, clips);
  s << "</svg>\n";
  return s.str();
}

}  // namespace essgraph::client
