// Path following: depth-first branch and bound over segments, receding horizon.
#include "essgraph/synth/path_search.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <span>

#include "essgraph/synth/resolve_constraints.h"
#include "synth/synthesis_internal.h"

namespace essgraph {
namespace {

using synth_internal::Clock;
using synth_internal::MsSince;

struct PathState {
  std::uint32_t node = 0;
  FloorMotion w;
  double sigma = 0;     ///< progress: arc length travelled by the root
  double schedule = 0;  ///< where a plan at the behaviours' natural speed would be
  Eigen::Vector2d p = Eigen::Vector2d::Zero();
  double cost = 0;           ///< objective so far (realism + path + label + speed)
  std::uint32_t frames = 0;  ///< output frames since the search root
  bool finished = false;
};

constexpr double kDeadEndPenalty = 1e4;
/// Off the path by more than this, the heading term points at the path ahead (SearchOptions::pursuit_m).
constexpr double kPursuitOffset = 0.1;

/// The path on the floor with cumulative arc lengths, for projections near a known progress.
struct FloorPath {
  std::vector<Eigen::Vector2d> p;
  std::vector<double> cum;  ///< cum[i]: arc length at point i
  explicit FloorPath(const PathConstraint& path) {
    for (const auto& q : path.points) {
      const Eigen::Vector2d v(q.x(), q.z());
      if (!p.empty() && (v - p.back()).norm() < 1e-9) continue;
      cum.push_back(p.empty() ? 0.0 : cum.back() + (v - p.back()).norm());
      p.push_back(v);
    }
  }
  double length() const { return cum.empty() ? 0 : cum.back(); }
  /// Closest point to q among path points with arc length in [lo, hi]: returns its arc length.
  double project(const Eigen::Vector2d& q, double lo, double hi, double* dist, std::size_t* seg = nullptr) const {
    std::size_t i = std::upper_bound(cum.begin(), cum.end(), lo) - cum.begin();
    // The segment holding lo; at or past the end, the last segment (so that a window beyond the path's
    // end still finds a segment and a finite distance).
    i = std::min(i > 0 ? i - 1 : 0, p.size() >= 2 ? p.size() - 2 : 0);
    lo = std::min(lo, length());
    hi = std::max(hi, lo);
    double best = std::numeric_limits<double>::infinity(), best_s = lo;
    if (seg) *seg = i;
    for (; i + 1 < p.size() && cum[i] <= hi; ++i) {
      const Eigen::Vector2d ab = p[i + 1] - p[i];
      const double len = cum[i + 1] - cum[i];
      double t = std::clamp((q - p[i]).dot(ab) / (len * len), 0.0, 1.0);
      double s = cum[i] + t * len;
      if (s < lo || s > hi) {
        s = std::clamp(s, lo, hi);
        t = (s - cum[i]) / len;
      }
      const double d = (p[i] + t * ab - q).norm();
      if (d < best) {
        best = d, best_s = s;
        if (seg) *seg = i;
      }
    }
    if (dist) *dist = best;
    return best_s;
  }
  /// The direction a root at q, at progress s on segment `seg` (from project), should head: towards
  /// the path point `ahead` metres further on (pursuit), or along the path when that point is near.
  Eigen::Vector2d heading(const Eigen::Vector2d& q, double s, std::size_t seg, double ahead) const {
    if (p.size() < 2) return Eigen::Vector2d(0, 1);
    const Eigen::Vector2d along = (p[seg + 1] - p[seg]) / (cum[seg + 1] - cum[seg]);
    if (ahead <= 0) return along;
    const double target = std::min(s + ahead, length());
    std::size_t j = seg;
    while (j + 2 < p.size() && cum[j + 1] < target) ++j;
    const Eigen::Vector2d to = p[j] + (p[j + 1] - p[j]) * ((target - cum[j]) / (cum[j + 1] - cum[j])) - q;
    const double d = to.norm();
    return d > 0.5 * ahead ? Eigen::Vector2d(to / d) : along;
  }
};

struct PathSearch {
  const BuiltGraph& g;
  const SynthesisIndex& idx;
  const PathConstraint& path;
  const SearchOptions& opt;
  FloorPath floor{path};
  double length = 0;
  double alpha_rel = 0;
  std::vector<int> label_of_interval{};  ///< per behaviour interval: label index

  // Budget of the current horizon.
  Clock::time_point deadline{};
  std::uint64_t expansion_limit = std::numeric_limits<std::uint64_t>::max();  ///< of the current horizon
  bool out_of_budget = false;
  bool cut = false;               ///< the wall clock ended this horizon's search (before its work budget)
  bool wall_is_backstop = false;  ///< a work budget is set: the wall clock only backs it up
  bool cancelled = false;
  bool truncated = false;
  std::uint64_t expansions = 0;
  /// Work done: frames scored (frame_cost calls, look-ahead samples included). What a search costs is
  /// about proportional to it on any graph, unlike expansions (a frame with 59 transitions costs 4x one
  /// with 15).
  mutable std::uint64_t work = 0;
  std::uint64_t work_limit = std::numeric_limits<std::uint64_t>::max();  ///< of the current horizon

  // Best of the current horizon.
  double best = std::numeric_limits<double>::infinity();
  std::vector<PlanStep> best_steps{};
  std::vector<PlanStep> current{};

  /// schedule[i]: frames a plan at the behaviours' natural speed takes from the path's end back to
  /// arc length i x kScheduleStep (the schedule's speed, as frame_cost's).
  static constexpr double kScheduleStep = 0.25;
  std::vector<double> schedule_to_end{};
  void make_schedule() {
    const auto steps = static_cast<std::size_t>(std::ceil(length / kScheduleStep));
    schedule_to_end.assign(steps + 1, 0.0);
    for (std::size_t i = steps; i-- > 0;) {
      const double a = double(i) * kScheduleStep;
      const int want = required_label(a);
      const double v = path.speed_mps > 0 ? path.speed_mps / idx.fps
                       : want >= 0        ? idx.label_speed[want]
                                          : idx.max_speed * 0.5;
      schedule_to_end[i] = schedule_to_end[i + 1] + std::min(kScheduleStep, length - a) / std::max(v, 1e-4);
    }
  }
  /// Frames the rest of the path takes on that schedule from progress sigma.
  double frames_to_end(double sigma) const {
    const auto i = static_cast<std::size_t>(std::clamp(sigma, 0.0, length) / kScheduleStep);
    return schedule_to_end[std::min(i, schedule_to_end.size() - 1)];
  }

  int required_label(double sigma) const {
    for (std::size_t i = 0; i < path.behaviours.size(); ++i)
      if (sigma >= path.behaviours[i].from_m && sigma <= path.behaviours[i].to_m) return label_of_interval[i];
    return -1;
  }

  /// One output frame at root position q of clip `clip`: deviation from the path (distance to the
  /// polyline near the current progress), heading against the path's direction, behaviour, speed,
  /// and time (a cost per frame, so that the plan advances).
  void frame_cost(PathState& s, const Eigen::Vector2d& q, std::uint32_t clip, std::uint32_t weight = 1) const {
    // weight > 1: q stands for the last of `weight` frames along a straight step (the look-ahead).
    const double wf = weight;
    ++work;
    const Eigen::Vector2d step = q - s.p;
    const double len = step.norm();
    s.p = q;
    s.frames += weight;
    // Progress is the root's projection on the path near the previous progress, advancing at most the
    // distance travelled (so the lower bound's frames-to-go stays admissible), and the deviation is the
    // distance to the path there. (Progress as the arc length travelled cannot recover: a plan that
    // has zig-zagged is measured against a point ahead of it that runs away as fast as it walks.)
    double e = 0;
    std::size_t seg = 0;
    s.sigma = floor.project(q, s.sigma, s.sigma + len, &e, &seg);
    const int want = required_label(s.schedule);
    s.schedule += wf * (path.speed_mps > 0 ? path.speed_mps / idx.fps
                        : want >= 0        ? idx.label_speed[want]
                                           : idx.max_speed * 0.5);
    s.cost += wf * (opt.w_path * e + opt.w_time + opt.w_lag * std::max(0.0, std::min(s.schedule, length) - s.sigma));
    if (len > 1e-4)
      s.cost += wf * opt.w_heading *
                (1 - step.dot(floor.heading(q, s.sigma, seg, e > kPursuitOffset ? opt.pursuit_m : 0.0)) / len);
    const int l = required_label(s.sigma);
    if (l >= 0 && !idx.clip_has_label[l][clip]) s.cost += wf * opt.w_label;
    if (path.speed_mps > 0) s.cost += wf * opt.w_speed * std::abs(len / wf * idx.fps - path.speed_mps);
    if (s.sigma >= length - 0.05) s.finished = true;
  }

  /// Admissible estimate of what remains after state s (to the path's end).
  double lower_bound(const PathState& s) const {
    if (s.finished) return 0;
    const double remaining = std::max(0.0, length - s.sigma);
    double lb = idx.max_speed > 0 ? (alpha_rel + opt.w_time) * remaining / idx.max_speed : 0;
    // Lag cannot shrink faster than the plan outruns the schedule; the part it must carry on for
    // while catching up is a lower bound only when the plan is behind and slower; keep it simple
    // and admissible: no lag term.
    const int l = required_label(s.sigma);
    if (l >= 0) lb += std::min<double>(idx.dist_to_label[l][s.node], 1e6);
    return lb;
  }

  /// Plays up to `count` original frames from s; appends the steps. False if none could be played.
  bool play(PathState& s, std::uint32_t count, std::vector<PlanStep>& steps) const {
    std::uint32_t played = 0;
    while (played < count && !s.finished) {
      const std::uint32_t next = idx.successor[s.node];
      if (next == kNoNode) break;
      s.w = s.w.then(idx.successor_motion[s.node]);
      s.cost += alpha_rel;
      frame_cost(s, s.w.apply(idx.root[next]), idx.clip_of[next]);
      steps.push_back({StepKind::kOriginal, s.node, next, -1, 1});
      s.node = next;
      ++played;
    }
    return played > 0;
  }

  void transition(PathState& s, std::size_t k, std::vector<PlanStep>& steps) const {
    const FloorMotion target = s.w.then(idx.edge_motion[k]);
    const std::vector<WarpStep> warp = g.EdgeWarp(k);
    const auto L = static_cast<std::uint32_t>(warp.size());
    for (std::uint32_t t = 1; t <= L; ++t) {
      const double lam = BlendWeight(t, L);
      const Eigen::Vector2d q =
          (1 - lam) * s.w.apply(idx.root[warp[t - 1].src]) + lam * target.apply(idx.root[warp[t - 1].dst]);
      frame_cost(s, q, idx.clip_of[lam < 0.5 ? warp[t - 1].src : warp[t - 1].dst]);
    }
    s.cost += g.graph.edges[k].cost / idx.distance_scale + opt.w_transition;
    steps.push_back({StepKind::kTransition, s.node, g.graph.edges[k].v, static_cast<long long>(k), L});
    s.node = g.graph.edges[k].v;
    s.w = target;
  }

  struct Child {
    PathState s;
    std::vector<PlanStep> steps;
    double key;
    double order = 0;
  };

  /// Ordering only (not a bound): cost + lower bound of s played on along its own clip for
  /// kLookAheadSteps x kLookAheadStride more frames (sampled every kLookAheadStride frames). Turning clips on a
  /// straight path, straight ones at a bend and slow ones that fall behind show their cost here, beyond
  /// the few frames a decision scores; without it the greedy descent drifted metres off the path.
  /// `fill` frames are scored (the samples stand for kLookAheadStride frames each, the last for the rest),
  /// so that children of one decision are compared over the same number of frames: a child that
  /// outputs fewer frames would otherwise look cheaper (the lower bound is weak per frame), which made
  /// the greedy descent take a transition at every decision.
  double ordering_key(const PathState& s, std::uint32_t fill) const {
    if (idx.trapped[s.node] && !s.finished) return s.cost + lower_bound(s) + kDeadEndPenalty;
    PathState probe = s;
    const std::uint32_t clip = idx.clip_of[s.node];
    for (std::uint32_t j = 0; j < kLookAheadSteps && fill > 0 && !probe.finished; ++j) {
      const std::uint32_t w = j + 1 == kLookAheadSteps ? fill : std::min(fill, kLookAheadStride);
      frame_cost(probe, s.w.apply(idx.ahead[s.node * kLookAheadSteps + j]), clip, w);
      fill -= w;
    }
    return probe.cost + lower_bound(probe);
  }

  /// A leaf of the horizon (the current steps ending in s): kept if its cost + lower bound + penalty
  /// beats the best so far.
  void consider_leaf(const PathState& s, double penalty) {
    const double total = s.cost + lower_bound(s) + penalty;
    if (total < best) {
      best = total;
      best_steps = current;
    }
  }

  /// A decision of the current horizon's search tree, kept across its discrepancy passes so that each
  /// decision is scored once: its best children in order, and the subtree of each child once visited.
  struct Node {
    bool expanded = false;
    std::vector<Child> children;
    std::vector<std::unique_ptr<Node>> sub;
  };
  bool lds_limited = false;  ///< this pass left out a child that was not pruned (for its discrepancy limit)

  /// Limited discrepancy search over the horizon: a pass with limit k visits the descents that leave
  /// the best-ordered child at up to k decisions, the discrepancies nearest the root first, so that
  /// a horizon's budget goes to the alternatives of its first decisions (the ones committed), not, as
  /// depth-first, to its last ones. Nodes are kept across passes (`node`): a pass scores only what the
  /// previous ones had not reached.
  void expand(const PathState& s, std::uint32_t horizon, int k, Node& node) {
    if (out_of_budget) return;
    // Out of budget only once a leaf exists: past it the search still completes its first (greedy,
    // best-first) descent, so every horizon commits something.
    if ((expansions >= expansion_limit || work >= work_limit) && !best_steps.empty()) {
      out_of_budget = true;
      return;
    }
    if (s.finished || s.frames >= horizon) {
      // (The look-ahead as a terminal cost here is worse on both characters.) A leaf that can
      // only run into an acyclic clip's end is a dead end the next horizon could not leave.
      consider_leaf(s, !s.finished && idx.trapped[s.node] ? kDeadEndPenalty : 0.0);
      // Past the deadline the first leaf is all a horizon gets: stop now, not at the next sampled check
      // (up to 127 expansions later, which made a 50 ms search take 200+ ms on a 3000-frame graph).
      if (Clock::now() > deadline) out_of_budget = cut = true;
      return;
    }
    if (!node.expanded) {
      node.expanded = true;
      if (++expansions % 128 == 0) {
        if (opt.cancel && opt.cancel->load(std::memory_order_relaxed)) {
          cancelled = out_of_budget = true;
          return;
        }
        if (!best_steps.empty() && Clock::now() > deadline) {
          out_of_budget = cut = true;
          return;
        }
      }
      node.children = children_of(s);
      node.sub.resize(node.children.size());
    }
    std::vector<Child>& children = node.children;
    if (children.empty()) {
      // A dead end (an acyclic clip's last frames without transitions): a candidate only if nothing
      // better exists, heavily penalised so the search prefers any way that keeps going.
      consider_leaf(s, kDeadEndPenalty);
      return;
    }
    auto descend = [&](std::size_t i, int kk) {
      const Child& c = children[i];
      if (opt.prune && c.key >= best) return;  // pruned (ordered by the look-ahead, so later children may not be)
      if (!node.sub[i]) node.sub[i] = std::make_unique<Node>();
      const std::size_t mark = current.size();
      current.insert(current.end(), c.steps.begin(), c.steps.end());
      expand(c.s, horizon, kk, *node.sub[i]);
      current.resize(mark);
    };
    if (k == 0) {
      for (std::size_t i = 1; i < children.size() && !lds_limited; ++i)
        lds_limited = !opt.prune || children[i].key < best;
      descend(0, 0);
      return;
    }
    for (std::size_t i = 1; i < children.size() && !out_of_budget; ++i) descend(i, k - 1);
    if (!out_of_budget) descend(0, k);
  }

  /// The children of decision s, best first by the look-ahead, at most max_children of them.
  std::vector<Child> children_of(const PathState& s) {
    std::vector<Child> children;
    {
      Child c{s, {}, 0};
      if (play(c.s, opt.run_frames, c.steps)) children.push_back(std::move(c));
    }
    for (std::uint32_t k = g.graph.out_begin[s.node]; k < g.graph.out_begin[s.node + 1]; ++k) {
      if (g.details[k].kind != EdgeKind::kTransition || idx.standing[g.graph.edges[k].v]) continue;
      Child c{s, {}, 0};
      transition(c.s, k, c.steps);
      play(c.s, opt.run_frames / 2, c.steps);
      children.push_back(std::move(c));
    }
    std::uint32_t longest = 0;
    for (const Child& c : children) longest = std::max(longest, c.s.frames - s.frames);
    for (Child& c : children) {
      c.key = c.s.cost + lower_bound(c.s);
      c.order = ordering_key(c.s, longest + kLookAheadSteps * kLookAheadStride - (c.s.frames - s.frames));
    }
    std::sort(children.begin(), children.end(), [](const Child& a, const Child& b) { return a.order < b.order; });
    if (opt.max_children > 0 && children.size() > opt.max_children) {
      children.resize(opt.max_children);  // the search is no longer exhaustive
      truncated = true;
    }
    return children;
  }
};

}  // namespace

/// The state of a path plan between horizons (PathPlanner's).
struct PlannerState {
  PathConstraint path;  // (before ps, which refers to it)
  SearchOptions opt;
  PathSearch ps;
  const Dataset* ds = nullptr;
  Plan plan;
  PathState committed;
  std::uint64_t start_work = 0, start_expansions = 0;
  double frame_cap = 0;
  double spent_ms = 0;  ///< wall clock spent in Step() so far (the backstop's measure)
  bool done = false;
  // Running figures over the committed frames (as the whole-plan ones: against the travelled arc length).
  std::vector<Eigen::Vector2d> trajectory;
  std::vector<std::uint32_t> clips;
  std::vector<double> progress;  ///< per output frame: the search's progress along the path (metres)
  FloorMotion w_end;
  std::size_t steps_traced = 0;
  double sigma = 0, error_sum = 0, error_max = 0;
  std::uint32_t mismatches = 0;

  PlannerState(const BuiltGraph& g, const SynthesisIndex& idx, PathConstraint p, const SearchOptions& o)
      : path(std::move(p)), opt(o), ps{g, idx, path, opt} {}
};

namespace {

/// Extends the trajectory and running figures over the steps committed since the last call.
void TraceCommitted(PlannerState& st) {
  const SynthesisIndex& idx = st.ps.idx;
  Plan& plan = st.plan;
  const std::size_t first = st.trajectory.size();
  if (st.trajectory.empty()) {
    st.w_end = plan.start_motion;
    st.trajectory.push_back(st.w_end.apply(idx.root[plan.start]));
    st.clips.push_back(idx.clip_of[plan.start]);
  }
  AppendRootTrajectory(st.ps.g, idx, std::span<const PlanStep>(plan.steps).subspan(st.steps_traced), st.w_end,
                       st.trajectory, &st.clips);
  st.steps_traced = plan.steps.size();
  for (std::size_t k = first; k < st.trajectory.size(); ++k) {
    if (k > 0) st.sigma += (st.trajectory[k] - st.trajectory[k - 1]).norm();
    double e = 0;
    st.ps.floor.project(st.trajectory[k], std::max(0.0, st.sigma - 2.0), st.sigma + 2.0, &e);
    st.error_sum += e;
    st.error_max = std::max(st.error_max, e);
    const int l = st.ps.required_label(st.sigma);
    if (l >= 0 && !idx.clip_has_label[l][st.clips[k]]) ++st.mismatches;
  }
  plan.path_error_mean_m = st.error_sum / double(st.trajectory.size());
  plan.path_error_max_m = st.error_max;
  plan.label_mismatch_frames = st.mismatches;
  plan.path_remaining_m = st.committed.finished ? 0.0 : std::max(0.0, st.ps.length - st.committed.sigma);
}

}  // namespace

PathPlanner::PathPlanner(std::unique_ptr<PlannerState> s) : s_(std::move(s)) {}
PathPlanner::~PathPlanner() = default;
PathPlanner::PathPlanner(PathPlanner&&) noexcept = default;
PathPlanner& PathPlanner::operator=(PathPlanner&&) noexcept = default;

StatusOr<PathPlanner> PathPlanner::Create(const Dataset& ds, const BuiltGraph& g, const SynthesisIndex& idx,
                                          PathConstraint path, const SearchOptions& opt,
                                          std::optional<PlanContinuation> from) {
  ESSGRAPH_RETURN_IF_ERROR(ValidatePath(path, ds));
  if (g.graph.n != idx.n || g.graph.n != ds.num_frames())
    return FailedPreconditionError("graph does not match the dataset");
  if (from && from->node >= idx.n) return InvalidArgumentError("path: continuation frame out of range");
  const auto t0 = Clock::now();
  auto st = std::make_unique<PlannerState>(g, idx, std::move(path), opt);
  st->ds = &ds;
  PathSearch& ps = st->ps;
  ps.length = ps.floor.length();
  ps.alpha_rel = g.params.alpha / idx.distance_scale;
  for (const BehaviourInterval& b : st->path.behaviours) ps.label_of_interval.push_back(idx.label_index(b.label));
  Plan& plan = st->plan;
  plan.optimal = true;
  PathState& committed = st->committed;
  const int first_label = ps.required_label(0);
  if (from) {
    // A continuation (steering): the plan starts where another left off, its clip placed as it was;
    // progress starts at the projection of the character on the new path's beginning.
    committed.node = from->node;
    committed.w = from->w;
    committed.p = from->w.apply(idx.root[from->node]);
    committed.sigma = ps.floor.project(committed.p, 0.0, std::min(2.0, ps.length), nullptr);
    committed.schedule = committed.sigma;
  } else {
    // Start: the frame (every other frame of the clips showing the first behaviour) whose first horizon
    // is cheapest; its clip is placed at the path's start, travel direction along the first tangent.
    Eigen::Vector2d tangent;
    const Eigen::Vector2d start_point = st->path.point_at(0, &tangent);
    bool have_start = false;
    double best_start = std::numeric_limits<double>::infinity();
    for (std::uint32_t f = 0; f < idx.n; f += 2) {
      if (first_label >= 0 && !idx.clip_has_label[first_label][idx.clip_of[f]]) continue;
      if (idx.successor[f] == kNoNode && g.graph.out_begin[f] == g.graph.out_begin[f + 1]) continue;
      Eigen::Vector2d v = idx.velocity[f];
      const double yaw = v.norm() > 1e-5 ? std::atan2(tangent.x(), tangent.y()) - std::atan2(v.x(), v.y()) : 0.0;
      PathState s;
      s.node = f;
      s.w = FloorMotion::FromYaw(yaw, Eigen::Vector2d::Zero());
      s.w.t = start_point - s.w.rotate(idx.root[f]);
      s.p = start_point;
      s.cost = 0;
      // Quick score: cost per frame of a short look-ahead along the clip; frames that cannot play that
      // far (the end of an acyclic clip is near) do not start a path.
      PathState probe = s;
      std::vector<PlanStep> tmp;
      const std::uint32_t look = opt.run_frames * 2;
      ps.play(probe, look, tmp);
      if (probe.frames < look && !probe.finished) continue;
      const double score = probe.cost / std::max<std::uint32_t>(1, probe.frames);
      if (score < best_start) {
        best_start = score;
        committed = s;
        have_start = true;
      }
    }
    if (!have_start)
      return FailedPreconditionError("no frame of the dataset can start the path (behaviour '" +
                                     (first_label >= 0 ? idx.labels[first_label] : std::string("any")) + "')");
  }
  st->start_work = ps.work;  // the choice of a start is not part of the budget
  st->start_expansions = ps.expansions;
  ps.make_schedule();
  plan.start = committed.node;
  plan.start_motion = committed.w;
  for (const auto& p : st->path.points) plan.requested.emplace_back(p.x(), p.z());
  // Frame cap: the path at a quarter of the fastest speed (plus two horizons), so a search that cannot
  // advance, or wanders off the path, ends with its error reported instead of growing a clip many
  // times the path's natural length (without the cap such plans are 10x longer and take 0.5 s of greedy horizons).
  st->frame_cap = std::min(1e6, 4.0 * ps.length / std::max(idx.max_speed, 1e-4) + 2 * opt.horizon_frames);
  st->progress.push_back(committed.sigma);
  SummarisePlan(ds, g, plan);
  TraceCommitted(*st);
  st->spent_ms = MsSince(t0);
  plan.search_ms = st->spent_ms;
  if (committed.finished) st->done = true;
  return PathPlanner(std::move(st));
}

bool PathPlanner::done() const { return s_->done; }
const Plan& PathPlanner::plan() const { return s_->plan; }
const std::vector<Eigen::Vector2d>& PathPlanner::trajectory() const { return s_->trajectory; }
const PathConstraint& PathPlanner::path() const { return s_->path; }
double PathPlanner::progress_at(std::uint32_t index) const {
  return s_->progress[std::min<std::size_t>(index, s_->progress.size() - 1)];
}

Status PathPlanner::Step() {
  PlannerState& st = *s_;
  if (st.done) return Status::Ok();
  const auto t0 = Clock::now();
  PathSearch& ps = st.ps;
  Plan& plan = st.plan;
  PathState& committed = st.committed;
  const SearchOptions& opt = st.opt;
  if (opt.cancel && opt.cancel->load()) return CancelledError("search cancelled");
  const auto finish = [&] {
    st.done = true;
    plan.optimal = plan.optimal && committed.finished;
  };
  if (committed.frames > st.frame_cap) {
    plan.optimal = false;
    finish();
    return Status::Ok();
  }
  ps.best = std::numeric_limits<double>::infinity();
  ps.best_steps.clear();
  ps.current.clear();
  ps.out_of_budget = false;
  ps.truncated = false;
  ps.cut = false;
  // Each horizon gets an equal share of what is left of the budget, over the horizons the rest of
  // the path takes at the behaviours' natural speed (at least one); once the budget is spent, horizons
  // are greedy (the first leaf of the best-first descent), so the plan completes in about the budget
  // however the path goes. (A share of the path's length at 60 % of the top speed, at least 1/16,
  // spends the whole budget in the first 16 horizons of a long path: the 30 s Bandai path is greedy
  // from 11 s on.) The budget counts work, not time, so the same request gives the same plan under
  // any load; the wall clock (budget_ms over all horizons) is only a backstop, reported as `cut`.
  const double horizons_left =
      std::max(1.0, std::ceil(ps.frames_to_end(committed.sigma) / std::max(1u, opt.commit_frames)));
  const auto share = [&](std::uint64_t total, std::uint64_t spent) {
    return spent >= total ? std::uint64_t(0) : static_cast<std::uint64_t>(double(total - spent) / horizons_left);
  };
  const bool counted = opt.max_work > 0 || opt.max_expansions > 0;
  const double left_ms = std::max(0.0, opt.budget_ms - st.spent_ms);
  // Without a work budget the wall clock is the budget: an equal share of it per horizon (at least 5 ms).
  const double horizon_ms = counted ? left_ms : std::min(left_ms, std::max(5.0, left_ms / horizons_left));
  ps.deadline = t0 + std::chrono::microseconds(static_cast<long long>(horizon_ms * 1000));
  ps.wall_is_backstop = counted;
  if (opt.max_expansions > 0)
    ps.expansion_limit = ps.expansions + share(opt.max_expansions, ps.expansions - st.start_expansions);
  if (opt.max_work > 0) ps.work_limit = ps.work + share(opt.max_work, ps.work - st.start_work);
  PathState root = committed;
  root.frames = 0;
  {
    PathSearch::Node tree;
    for (int k = 0;; ++k) {
      ps.lds_limited = false;
      ps.current.clear();
      ps.expand(root, opt.horizon_frames, k, tree);
      if (ps.out_of_budget || ps.cancelled || !ps.lds_limited) break;
    }
  }
  if (ps.cancelled) return CancelledError("search cancelled");
  if (ps.out_of_budget || ps.truncated) plan.optimal = false;
  if (ps.cut && ps.wall_is_backstop) plan.cut = true;
  if (ps.best_steps.empty()) {
    // Nothing playable (an acyclic clip's end without transitions): stop with what we have.
    plan.optimal = false;
    finish();
  } else {
    // Commit whole steps up to commit_frames.
    std::uint32_t frames = 0;
    const std::uint32_t total_before = committed.frames;
    for (const PlanStep& step : ps.best_steps) {
      std::vector<PlanStep> one;
      if (step.kind == StepKind::kOriginal) {
        ps.play(committed, 1, one);
      } else {
        ps.transition(committed, static_cast<std::size_t>(step.edge), one);
      }
      plan.steps.insert(plan.steps.end(), one.begin(), one.end());
      for (const PlanStep& o : one) st.progress.insert(st.progress.end(), o.frames, committed.sigma);
      frames += step.frames;
      if (frames >= opt.commit_frames || committed.finished) break;
    }
    committed.frames = total_before + frames;
    if (committed.finished) finish();
  }
  plan.expansions = ps.expansions;
  plan.work = ps.work;
  SummarisePlan(*st.ds, ps.g, plan);
  TraceCommitted(st);
  st.spent_ms += MsSince(t0);
  plan.search_ms = st.spent_ms;
  return Status::Ok();
}

StatusOr<Plan> PlanPath(const Dataset& ds, const BuiltGraph& g, const SynthesisIndex& idx, const PathConstraint& path,
                        const SearchOptions& opt) {
  ESSGRAPH_ASSIGN_OR_RETURN(PathPlanner planner, PathPlanner::Create(ds, g, idx, path, opt));
  while (!planner.done()) ESSGRAPH_RETURN_IF_ERROR(planner.Step());
  return planner.plan();
}

}  // namespace essgraph
