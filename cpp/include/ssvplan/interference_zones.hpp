// Interference zones the way robot vendors do them (KUKA workspaces, FANUC interference check, ABB World
// Zones): oriented boxes that at most one robot may occupy at a time. A robot requests every zone its
// next motion can touch before it starts that motion, waits at its current target until the request is
// granted, and releases a zone once none of its capsules is inside it and the rest of its motion cannot
// touch it.
//
// "Can touch" is decided over the whole motion, not on samples of it. A rest-to-rest filter motion
// without avoidance moves every joint monotonically from q_from to q_to, so the joint box spanned by the
// two contains the whole path; swept_bound.hpp bounds every capsule over a joint box with one FK at its
// centre. Boxes are split until each is proven clear of the zone or the evaluation budget is spent (then
// the motion counts as touching). With time-synchronized joints the path is the joint-space segment
// q_from -> q_to itself, so the segment is split into sub-segments (each spanning a much smaller box);
// without synchronization only boxes that cover the whole box are sound, so the box is split along its
// widest joint instead.
//
// "Inside": a capsule whose exact clearance to the zone box (obstacle.hpp) is <= margin_m.
// Units: metres, radians. Header-only, noexcept, no allocation (fixed-size stacks).
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <string>

#include <Eigen/Core>

#include "ssvplan/obstacle.hpp"
#include "ssvplan/planning_rules.hpp"
#include "ssvplan/robot_model.hpp"
#include "ssvplan/swept_bound.hpp"
#include "ssvplan/types.hpp"

namespace ssvplan {

/// Largest number of interference zones of a cell (one bit each in a zone mask).
constexpr int kMaxZones = 16;
/// Upper bound of MotionCheckOptions::max_evaluations.
constexpr int kMaxMotionCheckEvaluations = 128;

/// A named interference zone: an oriented box (Obstacle::box).
struct InterferenceZone {
  std::string name;
  Obstacle box{Obstacle::box(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero())};
};

/// Whether a capsule is inside a zone: exact clearance <= margin_m.
inline bool capsule_in_zone(const Capsule& capsule, const Obstacle& zone, double margin_m) noexcept {
  return capsule_obstacle_clearance(capsule, zone).clearance <= margin_m;
}

/// Whether any capsule of a robot (data: after forward_kinematics) is inside a zone.
inline bool robot_in_zone(const RobotData& data, const Obstacle& zone, double margin_m) noexcept {
  for (int k = 0; k < data.capsule_count(); ++k)
    if (capsule_in_zone(data.capsules()[k], zone, margin_m)) return true;
  return false;
}

struct MotionCheckOptions {
  /// Joints time-synchronized (the path is the segment q_from -> q_to): split along the segment.
  bool synchronized{false};
  /// Interval evaluations (one FK each) before the check gives up and reports "touches".
  int max_evaluations{48};
  /// Added to every half width: covers round-off of the filter around its target (rad or m).
  double joint_padding_rad{1e-6};
  /// A capsule closer than this to the zone counts as inside (m).
  double margin_m{0.0};
};

struct MotionCheckResult {
  bool touches{true};  ///< true: the motion may bring a capsule into the zone (or the budget ran out)
  int evaluations{0};
};

namespace internal {

/// A joint box spanned by two corners a and b (for a synchronized motion: two points of its segment).
struct JointPiece {
  JointVector a{};
  JointVector b{};
};

/// Smallest clearance (lower bound) of the robot's capsules to the zone over the box spanned by a and b.
inline double piece_lower_bound(const RobotModel& model, RobotData& scratch, const JointPiece& piece,
                                const Obstacle& zone, double padding) noexcept {
  const JointVector centre = 0.5 * (piece.a + piece.b);
  JointVector half = (0.5 * (piece.b - piece.a)).cwiseAbs();
  half.array() += padding;
  forward_kinematics(model, scratch, centre);
  double low = std::numeric_limits<double>::infinity();
  for (int k = 0; k < scratch.capsule_count(); ++k) {
    Capsule c = scratch.capsules()[k];
    c.radius += capsule_sweep_bound(model, scratch, k, half);
    low = std::min(low, capsule_obstacle_clearance(c, zone).clearance);
  }
  return low;
}

}  // namespace internal

/// Whether a rest-to-rest motion q_from -> q_to (each joint monotone; on the segment if synchronized) can
/// bring any capsule of the robot within options.margin_m of the zone. scratch: a RobotData of the model.
/// noexcept, no allocation; cost at most options.max_evaluations FKs.
inline MotionCheckResult motion_touches_zone(const RobotModel& model, RobotData& scratch, const JointVector& q_from,
                                             const JointVector& q_to, const Obstacle& zone,
                                             const MotionCheckOptions& options) noexcept {
  MotionCheckResult out;
  const int budget = std::clamp(options.max_evaluations, 1, kMaxMotionCheckEvaluations);
  std::array<internal::JointPiece, kMaxMotionCheckEvaluations + 2> stack{};
  int top = 0;
  stack[0].a = q_from;
  stack[0].b = q_to;
  top = 1;
  while (top > 0) {
    const internal::JointPiece piece = stack[static_cast<std::size_t>(--top)];
    if (out.evaluations >= budget) return out;  // touches: not proven
    ++out.evaluations;
    if (internal::piece_lower_bound(model, scratch, piece, zone, options.joint_padding_rad) > options.margin_m)
      continue;
    // The capsule at the piece's centre already inside (a synchronized path passes through it): touches.
    if (options.synchronized && robot_in_zone(scratch, zone, options.margin_m)) return out;
    if (top + 2 > static_cast<int>(stack.size())) return out;
    internal::JointPiece first = piece;
    internal::JointPiece second = piece;
    if (options.synchronized) {
      const JointVector mid = 0.5 * (piece.a + piece.b);
      first.b = mid;
      second.a = mid;
    } else {
      Eigen::Index j = 0;
      (piece.b - piece.a).cwiseAbs().maxCoeff(&j);
      const double mid = 0.5 * (piece.a[j] + piece.b[j]);
      first.b[j] = mid;
      second.a[j] = mid;
    }
    stack[static_cast<std::size_t>(top++)] = second;
    stack[static_cast<std::size_t>(top++)] = first;
  }
  out.touches = false;
  return out;
}

/// Axis-aligned bounds (world frame) of each capsule of the robot (radius included) over a rest-to-rest
/// motion, from `pieces` equal sub-segments (synchronized) or the whole joint box (pieces ignored).
/// lower/upper: one column per capsule (3 x capsule_count). noexcept, no allocation.
inline void motion_capsule_bounds(const RobotModel& model, RobotData& scratch, const JointVector& q_from,
                                  const JointVector& q_to, bool synchronized, int pieces, double padding,
                                  Eigen::Matrix<double, 3, kMaxCapsules>& lower,
                                  Eigen::Matrix<double, 3, kMaxCapsules>& upper) noexcept {
  lower.setConstant(std::numeric_limits<double>::infinity());
  upper.setConstant(-std::numeric_limits<double>::infinity());
  const int count = synchronized ? std::max(1, pieces) : 1;
  for (int p = 0; p < count; ++p) {
    const JointVector a = q_from + (q_to - q_from) * (static_cast<double>(p) / count);
    const JointVector b = q_from + (q_to - q_from) * (static_cast<double>(p + 1) / count);
    const JointVector centre = 0.5 * (a + b);
    JointVector half = (0.5 * (b - a)).cwiseAbs();
    half.array() += padding;
    forward_kinematics(model, scratch, centre);
    for (int k = 0; k < scratch.capsule_count(); ++k) {
      const Capsule& c = scratch.capsules()[k];
      const double r = c.radius + capsule_sweep_bound(model, scratch, k, half);
      lower.col(k) = lower.col(k).cwiseMin(c.p0.cwiseMin(c.p1).array().matrix() - Eigen::Vector3d::Constant(r));
      upper.col(k) = upper.col(k).cwiseMax(c.p0.cwiseMax(c.p1) + Eigen::Vector3d::Constant(r));
    }
  }
}

/// Which robot holds each zone, and the queue of waiting requests: first come first served, requests of
/// the same cycle by task priority (higher first), then robot index. A request is granted atomically (all
/// its zones or none: no robot holds some zones while it waits for others, so two robots cannot wait for
/// each other's zones unless one already rests inside a zone the other needs), and a zone an earlier
/// waiter wants is not given to a later one (a released zone is granted in request order), unless the
/// later one holds a zone the earlier waiter needs: that waiter cannot be granted before the later one has
/// moved on and released it (a robot resting inside a zone at its target, its home for instance, would
/// otherwise wait behind a robot that waits for it, for ever). noexcept, no allocation.
class ZoneTable {
 public:
  explicit ZoneTable(int zone_count = 0) noexcept { reset(zone_count); }

  void reset(int zone_count) noexcept {
    zone_count_ = std::clamp(zone_count, 0, kMaxZones);
    holder_.fill(-1);
    queue_size_ = 0;
  }
  int zone_count() const noexcept { return zone_count_; }
  /// The robot holding zone z, -1 if free.
  int holder(int zone) const noexcept {
    return zone >= 0 && zone < zone_count_ ? holder_[static_cast<std::size_t>(zone)] : -1;
  }
  /// Bit z set: the robot holds zone z.
  std::uint32_t held(int robot) const noexcept {
    std::uint32_t mask = 0;
    for (int z = 0; z < zone_count_; ++z)
      if (holder_[static_cast<std::size_t>(z)] == robot) mask |= 1u << z;
    return mask;
  }
  bool pending(int robot) const noexcept { return find(robot) >= 0; }
  /// Queues (or replaces) the robot's request for every zone of `mask`; `stamp` orders requests (the cycle
  /// number), `priority` breaks ties. False for a bad robot index or a full queue.
  bool request(int robot, std::uint32_t mask, int priority, std::int64_t stamp) noexcept {
    if (robot < 0 || robot >= kMaxRobots) return false;
    cancel(robot);
    if (queue_size_ >= kMaxRobots) return false;
    const Request r{robot, mask & all_zones(), priority, stamp};
    int at = queue_size_;
    while (at > 0 && before(r, queue_[static_cast<std::size_t>(at - 1)])) {
      queue_[static_cast<std::size_t>(at)] = queue_[static_cast<std::size_t>(at - 1)];
      --at;
    }
    queue_[static_cast<std::size_t>(at)] = r;
    ++queue_size_;
    return true;
  }
  void cancel(int robot) noexcept {
    const int at = find(robot);
    if (at < 0) return;
    for (int k = at; k + 1 < queue_size_; ++k)
      queue_[static_cast<std::size_t>(k)] = queue_[static_cast<std::size_t>(k + 1)];
    --queue_size_;
  }
  /// Grants every request that can be granted, in queue order; returns a bit per robot granted now.
  std::uint32_t grant() noexcept {
    std::uint32_t granted = 0;
    // The waiters before the current request: the zones each wants, and the robots it waits for (the
    // holders of those zones, and whom the waiters it yields to wait for).
    std::array<std::uint32_t, kMaxRobots> waiter_mask{};
    std::array<std::uint32_t, kMaxRobots> waiter_blockers{};
    int waiters = 0;
    int k = 0;
    while (k < queue_size_) {
      const Request r = queue_[static_cast<std::size_t>(k)];
      const std::uint32_t own = held(r.robot);
      std::uint32_t blockers = 0;
      for (int z = 0; z < zone_count_; ++z) {
        const int h = holder_[static_cast<std::size_t>(z)];
        if ((r.mask >> z & 1u) && h != -1 && h != r.robot) blockers |= std::uint32_t{1} << h;
      }
      bool free = blockers == 0;
      for (int w = 0; w < waiters; ++w) {
        const std::size_t at = static_cast<std::size_t>(w);
        if ((waiter_blockers[at] >> r.robot & 1u) || (r.mask & waiter_mask[at] & ~own) == 0) continue;
        free = false;
        blockers |= waiter_blockers[at];
      }
      if (!free) {
        waiter_mask[static_cast<std::size_t>(waiters)] = r.mask;
        waiter_blockers[static_cast<std::size_t>(waiters)] = blockers;
        ++waiters;
        ++k;
        continue;
      }
      for (int z = 0; z < zone_count_; ++z)
        if (r.mask >> z & 1u) holder_[static_cast<std::size_t>(z)] = r.robot;
      granted |= 1u << r.robot;
      cancel(r.robot);  // the entries after k move up by one: k stays
    }
    return granted;
  }
  /// The robot gives zone z back (nothing happens if it does not hold it).
  void release(int robot, int zone) noexcept {
    if (zone >= 0 && zone < zone_count_ && holder_[static_cast<std::size_t>(zone)] == robot)
      holder_[static_cast<std::size_t>(zone)] = -1;
  }

 private:
  struct Request {
    int robot{-1};
    std::uint32_t mask{0};
    int priority{0};
    std::int64_t stamp{0};
  };
  static bool before(const Request& x, const Request& y) noexcept {
    if (x.stamp != y.stamp) return x.stamp < y.stamp;
    if (x.priority != y.priority) return x.priority > y.priority;
    return x.robot < y.robot;
  }
  std::uint32_t all_zones() const noexcept { return zone_count_ >= 32 ? ~0u : (1u << zone_count_) - 1u; }
  int find(int robot) const noexcept {
    for (int k = 0; k < queue_size_; ++k)
      if (queue_[static_cast<std::size_t>(k)].robot == robot) return k;
    return -1;
  }

  int zone_count_{0};
  std::array<int, kMaxZones> holder_{};
  std::array<Request, kMaxRobots> queue_{};
  int queue_size_{0};
};

}  // namespace ssvplan
