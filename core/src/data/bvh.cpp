// BVH parsing: a hand-written scanner (the format is whitespace-separated tokens in the HIERARCHY and
// one frame per line in MOTION), so that every error can name the source and the line.
#include "essgraph/data/bvh.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <unordered_map>

#include "util/text_guard.h"
#include "util/text_number.h"

namespace essgraph {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// Reads whitespace-separated tokens ('{' and '}' are always tokens of their own) and tracks lines.
class Scanner {
 public:
  explicit Scanner(std::string_view text) : text_(text) {}

  /// Bytes not read yet.
  std::size_t remaining() const { return text_.size() - pos_; }

  struct Token {
    std::string_view text;  ///< empty at end of input
    int line = 0;
  };

  Token Next() {
    SkipSpace();
    Token t{{}, line_};
    if (pos_ >= text_.size()) return t;
    const std::size_t start = pos_;
    if (text_[pos_] == '{' || text_[pos_] == '}') {
      ++pos_;
    } else {
      while (pos_ < text_.size() && !IsSpace(text_[pos_]) && text_[pos_] != '{' && text_[pos_] != '}') ++pos_;
    }
    t.text = text_.substr(start, pos_ - start);
    return t;
  }

  /// The rest of the current line (after the last token read), then moves to the next line.
  /// Returns false at end of input.
  bool NextLine(std::string_view& line, int& line_number) {
    if (pos_ >= text_.size()) return false;
    const std::size_t end = text_.find('\n', pos_);
    const std::size_t stop = end == std::string_view::npos ? text_.size() : end;
    line = text_.substr(pos_, stop - pos_);
    line_number = line_;
    pos_ = end == std::string_view::npos ? text_.size() : end + 1;
    ++line_;
    return true;
  }

  /// Skips to the start of the next line (discarding the rest of the current one).
  void FinishLine() {
    std::string_view ignored;
    int n = 0;
    (void)NextLine(ignored, n);
  }

 private:
  static bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }
  void SkipSpace() {
    while (pos_ < text_.size() && IsSpace(text_[pos_])) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }

  std::string_view text_;
  std::size_t pos_ = 0;
  int line_ = 1;
};

/// "0.0001", "1": a limit as a message writes it.
std::string Shortest(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::optional<double> ParseNumber(std::string_view s) { return text_number::ParseNumber<double>(s); }
std::optional<std::uint32_t> ParseCount(std::string_view s) { return text_number::ParseNumber<std::uint32_t>(s); }

std::optional<BvhChannel> ParseChannel(std::string_view s) {
  static constexpr std::pair<std::string_view, BvhChannel> kNames[] = {
      {"Xposition", BvhChannel::kXposition}, {"Yposition", BvhChannel::kYposition},
      {"Zposition", BvhChannel::kZposition}, {"Xrotation", BvhChannel::kXrotation},
      {"Yrotation", BvhChannel::kYrotation}, {"Zrotation", BvhChannel::kZrotation}};
  for (const auto& [name, c] : kNames)
    if (s == name) return c;
  return std::nullopt;
}

std::string Quote(std::string_view s) {
  if (s.empty()) return "end of file";
  std::string q;  // (built by append: GCC 12 warns falsely on "'" + std::string + "'")
  q.reserve(s.size() + 2);
  q.push_back('\'');
  q.append(text_guard::Printable(s));
  q.push_back('\'');
  return q;
}

/// Parser state for one text. All errors go through Error() so they carry "source: line N: ".
class BvhParser {
 public:
  BvhParser(std::string_view text, std::string_view source) : scan_(text), source_(source) {}

  StatusOr<BvhData> Parse() {
    out_.source = std::string(source_);
    ESSGRAPH_RETURN_IF_ERROR(ParseHierarchy());
    ESSGRAPH_RETURN_IF_ERROR(ParseMotion());
    return std::move(out_);
  }

 private:
  Status Error(int line, const std::string& what) const {
    return InvalidArgumentError(std::string(source_) + ": line " + std::to_string(line) + ": " + what);
  }
  Status Truncated(int line, const std::string& what) const {
    return DataLossError(std::string(source_) + ": line " + std::to_string(line) + ": file ends " + what +
                         " (truncated?)");
  }

  Status Expect(std::string_view want, const std::string& context) {
    const auto t = scan_.Next();
    if (t.text.empty()) return Truncated(t.line, "where '" + std::string(want) + "' was expected " + context);
    if (t.text != want)
      return Error(t.line, "unexpected token " + Quote(t.text) + ", expected '" + std::string(want) + "' " + context);
    return Status::Ok();
  }

  Status ReadVector(Eigen::Vector3d& v, const std::string& context) {
    for (int k = 0; k < 3; ++k) {
      const auto t = scan_.Next();
      if (t.text.empty()) return Truncated(t.line, "inside OFFSET " + context);
      const auto x = ParseNumber(t.text);
      if (!x) return Error(t.line, "unexpected token " + Quote(t.text) + ", expected a number in OFFSET " + context);
      if (!std::isfinite(*x)) return Error(t.line, "OFFSET " + context + " is not finite: " + Quote(t.text));
      v[k] = *x;
    }
    return Status::Ok();
  }

  Status ParseHierarchy() {
    const auto first = scan_.Next();
    if (first.text != "HIERARCHY")
      return first.text.empty() ? Truncated(first.line, "before HIERARCHY (empty file)")
                                : Error(first.line, "unexpected token " + Quote(first.text) + ", expected 'HIERARCHY'");
    while (true) {
      const auto t = scan_.Next();
      if (t.text == "ROOT") {
        ESSGRAPH_RETURN_IF_ERROR(ParseJoint(-1, t.line, 0));
      } else if (t.text == "MOTION") {
        if (out_.skeleton.joints.empty()) return Error(t.line, "empty hierarchy: MOTION before any ROOT joint");
        return Status::Ok();
      } else if (t.text.empty()) {
        return Truncated(t.line, out_.skeleton.joints.empty() ? "in HIERARCHY before any ROOT joint" : "before MOTION");
      } else {
        return Error(t.line, "unexpected token " + Quote(t.text) + ", expected 'ROOT' or 'MOTION'");
      }
    }
  }

  // After "ROOT" / "JOINT": name { OFFSET x y z CHANNELS n ... (JOINT ... | End Site { ... })* }
  Status ParseJoint(int parent, int line, int depth) {
    if (depth > 256) return Error(line, "hierarchy deeper than 256 joints");
    const auto name = scan_.Next();
    if (name.text.empty()) return Truncated(name.line, "where a joint name was expected");
    if (name.text == "{" || name.text == "}")
      return Error(name.line, "unexpected token " + Quote(name.text) + ", expected a joint name");
    const std::string jname(name.text);
    if (const auto it = first_line_.find(jname); it != first_line_.end())
      return Error(name.line,
                   "duplicate joint name '" + jname + "' (first defined at line " + std::to_string(it->second) + ")");
    first_line_[jname] = name.line;
    const int index = static_cast<int>(out_.skeleton.joints.size());
    out_.skeleton.joints.push_back(Joint{jname, parent, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()});
    out_.channels.emplace_back();
    const std::string context = "of joint '" + jname + "'";
    ESSGRAPH_RETURN_IF_ERROR(Expect("{", "after joint name '" + jname + "'"));
    bool have_channels = false;
    while (true) {
      const auto t = scan_.Next();
      if (t.text == "OFFSET") {
        ESSGRAPH_RETURN_IF_ERROR(ReadVector(out_.skeleton.joints[index].offset, context));
      } else if (t.text == "CHANNELS") {
        if (have_channels) return Error(t.line, "second CHANNELS line " + context);
        have_channels = true;
        ESSGRAPH_RETURN_IF_ERROR(ParseChannels(index, context));
      } else if (t.text == "JOINT") {
        ESSGRAPH_RETURN_IF_ERROR(ParseJoint(index, t.line, depth + 1));
      } else if (t.text == "End") {
        ESSGRAPH_RETURN_IF_ERROR(Expect("Site", "after 'End' in joint '" + jname + "'"));
        ESSGRAPH_RETURN_IF_ERROR(Expect("{", "after 'End Site' in joint '" + jname + "'"));
        ESSGRAPH_RETURN_IF_ERROR(Expect("OFFSET", "in the End Site " + context));
        ESSGRAPH_RETURN_IF_ERROR(ReadVector(out_.skeleton.joints[index].end_site, "of the End Site " + context));
        ESSGRAPH_RETURN_IF_ERROR(Expect("}", "closing the End Site " + context));
      } else if (t.text == "}") {
        return Status::Ok();
      } else if (t.text.empty()) {
        return Truncated(t.line, "inside joint '" + jname + "' (missing '}')");
      } else {
        return Error(t.line, "unexpected token " + Quote(t.text) + " in joint '" + jname +
                                 "', expected OFFSET, CHANNELS, JOINT, End Site or '}'");
      }
    }
  }

  Status ParseChannels(int joint, const std::string& context) {
    const auto n = scan_.Next();
    if (n.text.empty()) return Truncated(n.line, "inside CHANNELS " + context);
    const auto count = ParseCount(n.text);
    if (!count || *count > 6)
      return Error(n.line, "CHANNELS " + context + " must be followed by a count 0..6, got " + Quote(n.text));
    BvhJointChannels& jc = out_.channels[joint];
    jc.first_column = out_.num_channels;
    for (std::uint32_t k = 0; k < *count; ++k) {
      const auto t = scan_.Next();
      if (t.text.empty()) return Truncated(t.line, "inside CHANNELS " + context);
      const auto c = ParseChannel(t.text);
      if (!c)
        return Error(t.line,
                     "unknown channel " + Quote(t.text) + " " + context + " (expected X/Y/Z position or rotation)");
      if (std::find(jc.channels.begin(), jc.channels.end(), *c) != jc.channels.end())
        return Error(t.line, "channel " + Quote(t.text) + " listed twice " + context);
      jc.channels.push_back(*c);
    }
    out_.num_channels += *count;
    return Status::Ok();
  }

  Status ParseMotion() {
    // "Frames:" N
    const auto frames_kw = scan_.Next();
    if (frames_kw.text.empty()) return Truncated(frames_kw.line, "after MOTION, where 'Frames:' was expected");
    if (frames_kw.text != "Frames:")
      return Error(frames_kw.line, "unexpected token " + Quote(frames_kw.text) + ", expected 'Frames:'");
    const auto frames = scan_.Next();
    if (frames.text.empty()) return Truncated(frames.line, "after 'Frames:'");
    const auto num_frames = ParseCount(frames.text);
    if (!num_frames) return Error(frames.line, "frame count must be a non-negative integer, got " + Quote(frames.text));
    if (*num_frames == 0) return Error(frames.line, "'Frames: 0': a motion needs at least one frame");
    if (*num_frames > kMaxBvhFrames)
      return Error(frames.line, "'Frames: " + std::to_string(*num_frames) + "' exceeds the limit of " +
                                    std::to_string(kMaxBvhFrames) + " frames per file");
    if (std::uint64_t(*num_frames) * out_.skeleton.size() > kMaxBvhPoses)
      return Error(frames.line, "'Frames: " + std::to_string(*num_frames) + "' of " +
                                    std::to_string(out_.skeleton.size()) + " joints exceeds the limit of " +
                                    std::to_string(kMaxBvhPoses) + " joint poses per file");
    // "Frame Time:" t
    ESSGRAPH_RETURN_IF_ERROR(Expect("Frame", "(as in 'Frame Time:')"));
    ESSGRAPH_RETURN_IF_ERROR(Expect("Time:", "(as in 'Frame Time:')"));
    const auto ft = scan_.Next();
    if (ft.text.empty()) return Truncated(ft.line, "after 'Frame Time:'");
    const auto frame_time = ParseNumber(ft.text);
    if (!frame_time) return Error(ft.line, "frame time must be a number, got " + Quote(ft.text));
    if (!std::isfinite(*frame_time) || *frame_time <= 0)
      return Error(ft.line, "frame time must be positive and finite, got " + text_guard::Printable(ft.text));
    if (*frame_time < kMinBvhFrameTime || *frame_time > kMaxBvhFrameTime)
      return Error(ft.line, "frame time " + text_guard::Printable(ft.text) + " s is outside " +
                                Shortest(kMinBvhFrameTime) + ".." + Shortest(kMaxBvhFrameTime) + " s");
    out_.frame_time = *frame_time;
    scan_.FinishLine();

    Motion& m = out_.motion;
    m.fps = 1.0 / *frame_time;
    m.num_joints = out_.skeleton.size();
    m.num_frames = *num_frames;
    // Room for the declared frames only as far as the rest of the file can hold them (a frame line takes
    // at least two bytes per value); the motion grows as lines are read.
    const std::size_t line_bytes = 2 * std::max<std::size_t>(out_.num_channels, 1);
    m.local.reserve(std::min<std::size_t>(*num_frames, scan_.remaining() / line_bytes + 1) * m.num_joints);
    std::vector<double> values;
    values.reserve(out_.num_channels);
    std::uint32_t frame = 0;
    std::string_view line;
    int line_number = 0;
    int last_line = ft.line;
    while (scan_.NextLine(line, line_number)) {
      last_line = line_number;
      if (line.find_first_not_of(" \t\r\f\v") == std::string_view::npos) continue;  // blank line
      if (frame == *num_frames)
        return Error(line_number, "more frame lines than declared ('Frames: " + std::to_string(*num_frames) + "')");
      ESSGRAPH_RETURN_IF_ERROR(ReadFrameLine(line, line_number, frame, values));
      m.local.resize(m.local.size() + m.num_joints);
      SetFramePose(frame, values);
      ++frame;
    }
    if (frame < *num_frames)
      return Truncated(last_line, "after " + std::to_string(frame) + " of " + std::to_string(*num_frames) +
                                      " frames declared in 'Frames:'");
    return Status::Ok();
  }

  /// Which joint and channel a value column belongs to, for messages.
  std::string ColumnName(std::uint32_t column) const {
    for (std::size_t j = 0; j < out_.channels.size(); ++j) {
      const auto& jc = out_.channels[j];
      if (column >= jc.first_column && column < jc.first_column + jc.channels.size())
        return std::string(BvhChannelName(jc.channels[column - jc.first_column])) + " of joint '" +
               out_.skeleton.joints[j].name + "'";
    }
    return "?";
  }

  Status ReadFrameLine(std::string_view line, int line_number, std::uint32_t frame, std::vector<double>& values) {
    values.clear();
    std::size_t pos = 0;
    while (true) {
      pos = line.find_first_not_of(" \t\r\f\v", pos);
      if (pos == std::string_view::npos) break;
      std::size_t end = line.find_first_of(" \t\r\f\v", pos);
      if (end == std::string_view::npos) end = line.size();
      const std::string_view tok = line.substr(pos, end - pos);
      const auto v = ParseNumber(tok);
      if (!v) return Error(line_number, "frame " + std::to_string(frame) + ": " + Quote(tok) + " is not a number");
      if (values.size() < out_.num_channels && !std::isfinite(*v))
        return Error(line_number, "frame " + std::to_string(frame) + ": value " + text_guard::Printable(tok) + " (" +
                                      ColumnName(static_cast<std::uint32_t>(values.size())) + ") is not finite");
      values.push_back(*v);
      pos = end;
    }
    if (values.size() != out_.num_channels)
      return Error(line_number, "frame " + std::to_string(frame) + " has " + std::to_string(values.size()) +
                                    " values, expected " + std::to_string(out_.num_channels));
    return Status::Ok();
  }

  void SetFramePose(std::uint32_t frame, const std::vector<double>& values) {
    for (std::uint32_t j = 0; j < out_.skeleton.size(); ++j) {
      LocalPose& p = out_.motion.at(frame, j);
      p.translation = out_.skeleton.joints[j].offset;
      p.rotation = Eigen::Quaterniond::Identity();
      const BvhJointChannels& jc = out_.channels[j];
      for (std::size_t k = 0; k < jc.channels.size(); ++k) {
        const double v = values[jc.first_column + k];
        const BvhChannel c = jc.channels[k];
        switch (c) {
          case BvhChannel::kXposition:
            p.translation.x() = v;
            break;
          case BvhChannel::kYposition:
            p.translation.y() = v;
            break;
          case BvhChannel::kZposition:
            p.translation.z() = v;
            break;
          case BvhChannel::kXrotation:
          case BvhChannel::kYrotation:
          case BvhChannel::kZrotation: {
            const Eigen::Vector3d axis = c == BvhChannel::kXrotation   ? Eigen::Vector3d::UnitX()
                                         : c == BvhChannel::kYrotation ? Eigen::Vector3d::UnitY()
                                                                       : Eigen::Vector3d::UnitZ();
            // Intrinsic composition in listed order: R = R_first * R_second * R_third.
            p.rotation = p.rotation * Eigen::Quaterniond(Eigen::AngleAxisd(v * kPi / 180.0, axis));
            break;
          }
        }
      }
      p.rotation.normalize();
    }
  }

  Scanner scan_;
  std::string_view source_;
  BvhData out_;
  std::unordered_map<std::string, int> first_line_;
};

/// World positions of every joint and (for joints with a non-zero end site) end site.
void AppendJointPoints(const Skeleton& skel, const std::vector<Eigen::Isometry3d>& g,
                       std::vector<Eigen::Vector3d>& pts) {
  for (std::size_t j = 0; j < skel.size(); ++j) {
    pts.push_back(g[j].translation());
    if (skel.joints[j].end_site.squaredNorm() > 0) pts.push_back(g[j] * skel.joints[j].end_site);
  }
}

std::vector<Eigen::Isometry3d> FrameGlobals(const BvhData& bvh, std::uint32_t f) {
  return ForwardKinematics(bvh.skeleton,
                           std::span<const LocalPose>(bvh.motion.local.data() + std::size_t(f) * bvh.motion.num_joints,
                                                      bvh.motion.num_joints));
}

}  // namespace

const char* BvhChannelName(BvhChannel c) {
  switch (c) {
    case BvhChannel::kXposition:
      return "Xposition";
    case BvhChannel::kYposition:
      return "Yposition";
    case BvhChannel::kZposition:
      return "Zposition";
    case BvhChannel::kXrotation:
      return "Xrotation";
    case BvhChannel::kYrotation:
      return "Yrotation";
    case BvhChannel::kZrotation:
      return "Zrotation";
  }
  return "?";
}

bool BvhJointChannels::has_position() const {
  return std::any_of(channels.begin(), channels.end(), [](BvhChannel c) {
    return c == BvhChannel::kXposition || c == BvhChannel::kYposition || c == BvhChannel::kZposition;
  });
}

bool BvhJointChannels::has_rotation() const {
  return std::any_of(channels.begin(), channels.end(), [](BvhChannel c) {
    return c == BvhChannel::kXrotation || c == BvhChannel::kYrotation || c == BvhChannel::kZrotation;
  });
}

StatusOr<BvhData> ParseBvhText(std::string_view text, std::string_view source_name) {
  return BvhParser(text_guard::SkipUtf8Bom(text), source_name).Parse();
}

StatusOr<BvhData> ParseBvhFile(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return NotFoundError("BVH file not found: " + path.string());
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFoundError("cannot open BVH file: " + path.string());
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return DataLossError("error reading BVH file: " + path.string());
  const std::string text = ss.str();
  return ParseBvhText(text, path.string());
}

void ScaleBvh(BvhData& bvh, double scale) {
  for (Joint& j : bvh.skeleton.joints) {
    j.offset *= scale;
    j.end_site *= scale;
  }
  for (LocalPose& p : bvh.motion.local) p.translation *= scale;
  bvh.units_to_metres *= scale;
}

double GuessBvhUnitsToMetres(const BvhData& bvh) {
  if (bvh.skeleton.size() == 0) return 1.0;
  std::vector<Eigen::Vector3d> pts;
  double height = 0;
  const auto extent = [&pts]() {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const auto& p : pts) {
      lo = std::min(lo, p.y());
      hi = std::max(hi, p.y());
    }
    return pts.empty() ? 0.0 : hi - lo;
  };
  AppendJointPoints(bvh.skeleton, RestPoseGlobals(bvh.skeleton), pts);
  height = extent();
  const std::uint32_t nf = bvh.motion.num_frames;
  const std::uint32_t samples = std::min<std::uint32_t>(nf, 16);
  for (std::uint32_t s = 0; s < samples; ++s) {
    const std::uint32_t f = samples == 1 ? 0 : static_cast<std::uint32_t>(std::size_t(s) * (nf - 1) / (samples - 1));
    pts.clear();
    AppendJointPoints(bvh.skeleton, FrameGlobals(bvh, f), pts);
    height = std::max(height, extent());
  }
  if (!(height > 0)) return 1.0;
  static constexpr double kCandidates[] = {1.0, 0.1, 0.01, 0.001, 0.0254, kCmuUnitsToMetres};
  constexpr double kHumanHeight = 1.7;
  double best = 1.0, best_err = std::numeric_limits<double>::infinity();
  for (double unit : kCandidates) {
    const double err = std::abs(std::log(height * unit / kHumanHeight));
    if (err < best_err) {
      best_err = err;
      best = unit;
    }
  }
  return best;
}

int FindBvhRootMotionJoint(const BvhData& bvh) {
  const Skeleton& skel = bvh.skeleton;
  double size = 0;
  for (const Joint& j : skel.joints) size += j.offset.norm() + j.end_site.norm();
  const double tol = std::max(size, 1e-12) * 1e-6;
  const std::uint32_t nf = bvh.motion.num_frames;
  std::vector<Eigen::Vector3d> first;
  std::vector<double> moved(skel.size(), 0.0);
  for (std::uint32_t f = 0; f < nf; ++f) {
    const auto g = FrameGlobals(bvh, f);
    if (f == 0)
      for (const auto& x : g) first.push_back(x.translation());
    for (std::size_t j = 0; j < skel.size(); ++j) moved[j] = std::max(moved[j], (g[j].translation() - first[j]).norm());
  }
  int first_with_position = -1;
  for (std::size_t j = 0; j < skel.size(); ++j) {
    if (j >= bvh.channels.size() || !bvh.channels[j].has_position()) continue;
    if (first_with_position < 0) first_with_position = static_cast<int>(j);
    if (moved[j] > tol) return static_cast<int>(j);
  }
  return first_with_position >= 0 ? first_with_position : 0;
}

StatusOr<std::vector<Eigen::Vector3d>> BvhJointTrajectory(const BvhData& bvh, std::string_view joint) {
  if (bvh.skeleton.size() == 0) return FailedPreconditionError(bvh.source + ": empty skeleton");
  int j = 0;
  if (joint.empty()) {
    j = FindBvhRootMotionJoint(bvh);
  } else {
    j = bvh.skeleton.find(std::string(joint));
    if (j < 0) return NotFoundError(bvh.source + ": no joint named '" + std::string(joint) + "'");
  }
  std::vector<Eigen::Vector3d> out;
  out.reserve(bvh.motion.num_frames);
  for (std::uint32_t f = 0; f < bvh.motion.num_frames; ++f) out.push_back(FrameGlobals(bvh, f)[j].translation());
  return out;
}

double PathLength(std::span<const Eigen::Vector3d> points, bool horizontal_only) {
  double len = 0;
  for (std::size_t i = 1; i < points.size(); ++i) {
    Eigen::Vector3d d = points[i] - points[i - 1];
    if (horizontal_only) d.y() = 0;
    len += d.norm();
  }
  return len;
}

Status ResampleBvh(BvhData& bvh, double target_fps) {
  ESSGRAPH_ASSIGN_OR_RETURN(Motion m, Resample(bvh.motion, target_fps));
  bvh.motion = std::move(m);
  bvh.frame_time = 1.0 / target_fps;
  return Status::Ok();
}

}  // namespace essgraph
