// The safety guard: the braking law and its closed form, the sweep bound it rests on (against brute-force
// FK, also on random chains with prismatic joints, offset axes and base capsules), and the guarantee
// itself. Robots are sent at each other (mode none, and ssv) in 2- to 4-robot cells and random chains;
// after every cycle the committed motion is sampled within the cycle (constant acceleration, as the
// filter's update) and every robot is braked to rest from the committed state, sampled too: neither may
// come closer than guard_margin_m. Without the guard the same head-on tasks collide.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "ssvplan/planner.hpp"
#include "ssvplan/swept_bound.hpp"

#include "allocation_counter.hpp"
#include "cell_test_support.hpp"

using ssvplan_test::g_allocations;

namespace {

using ssvplan::JointVector;
using ssvplan::Planner;
using ssvplan::PlannerMode;
using ssvplan::PlannerRobot;
using ssvplan::PlannerSettings;
using ssvplan::PlannerStatus;
using ssvplan::RobotData;
using ssvplan::RobotModel;

using ssvplan_test::base;
using ssvplan_test::kRobotFile;

TEST(Guard, BrakeClosedFormMatchesTheSteps) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> velocity(-4.0, 4.0), accel(0.5, 30.0), period(0.0005, 0.01);
  std::uniform_int_distribution<int> multiple(1, 300);
  for (int trial = 0; trial < 6000; ++trial) {
    const double a = accel(rng);
    const double T = period(rng);
    // Every third speed is a whole number of cycles' braking, or one ulp off it: the cycle count of the
    // steps and of the closed form must still agree.
    double v0 = trial == 0 ? 0.0 : velocity(rng);
    if (trial % 3 == 1) v0 = std::copysign(multiple(rng) * a * T, v0);
    if (trial % 6 == 4) v0 = std::nextafter(v0, trial % 12 == 4 ? 0.0 : 2.0 * v0);
    const int cycles = ssvplan::brake_axis_cycles(v0, T, a);
    double x = 0.3;
    double v = v0;
    for (int n = 1; n <= cycles + 2; ++n) {
      const ssvplan::AxisFilterOutput out = ssvplan::brake_axis_step(x, v, T, a);
      EXPECT_LE(std::abs(out.acceleration), a * (1.0 + 2e-9));
      EXPECT_TRUE(out.velocity == 0.0 || std::signbit(out.velocity) == std::signbit(v0)) << "braking reverses";
      x = out.position;
      v = out.velocity;
      // The steps accumulate an ulp or so of rounding per cycle; the closed form does not.
      EXPECT_NEAR(x, ssvplan::brake_axis_position(0.3, v0, T, a, n), 1e-15 * n * std::max(1.0, std::abs(x)) + 1e-13)
          << "n = " << n;
      EXPECT_EQ(v == 0.0, n >= cycles) << "v0 = " << v0 << ", n = " << n << ", cycles = " << cycles;
    }
    // Continuous braking stops within v^2 / 2a; the discrete law within one more cycle's travel.
    EXPECT_LE(std::abs(x - 0.3), v0 * v0 / (2.0 * a) + std::abs(v0) * T + 1e-12);
  }
}

#ifdef SSVPLAN_TEST_COUNTS_MALLOC
TEST(Guard, AllocationCounterSeesMallocToo) {  // the allocation checks below would be blind otherwise
  const long before = g_allocations.load();
  void* volatile p = std::malloc(24);
  std::free(p);
  EXPECT_EQ(g_allocations.load() - before, 1);
}
#endif

TEST(Guard, FilterBrakeStopsAtAMax) {
  ssvplan::DynamicNonlinearFilter filter(JointVector::Constant(3, 3.0), JointVector::Constant(3, 15.0), 0.004);
  JointVector q(3), qd(3);
  q << 0.1, -0.2, 0.3;
  qd << 2.9, -1.0, 0.0;
  filter.reset(q, qd);
  int steps = 0;
  while (filter.brake() != ssvplan::FilterStatus::Arrived) {
    ASSERT_LT(++steps, 100);
    EXPECT_LE(filter.acceleration().cwiseAbs().maxCoeff(), 15.0 + 1e-9);
  }
  EXPECT_EQ(steps + 1, ssvplan::brake_axis_cycles(2.9, 0.004, 15.0));
  EXPECT_TRUE(filter.velocity().isZero(0.0));
  EXPECT_NEAR(filter.position()[0], ssvplan::brake_axis_position(0.1, 2.9, 0.004, 15.0, 1000), 1e-12);
}

// For any q in a joint box, every point of a capsule's axis lies within capsule_sweep_bound of its
// position at the box centre: brute force over random boxes and random points in them.
TEST(Guard, SweepBoundCoversTheMotionInAJointBox) {
  const RobotModel model = RobotModel::from_description_file(kRobotFile, base(0.2, 30.0));
  RobotData centre_data(model), data(model);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  double tightest = 0.0;  // largest ratio of the motion to its bound: the bound is not vacuous
  for (int trial = 0; trial < 3000; ++trial) {
    JointVector centre(model.dof()), half(model.dof()), q(model.dof());
    for (int j = 0; j < model.dof(); ++j) {
      centre[j] = model.lower()[j] + unit(rng) * (model.upper()[j] - model.lower()[j]);
      half[j] = (trial % 3 == 0 ? 1.0 : 0.05) * unit(rng) * (trial % 5 == 0 && j != trial % 6 ? 0.0 : 1.0);
      q[j] = centre[j] + (2.0 * unit(rng) - 1.0) * half[j];
    }
    ssvplan::forward_kinematics(model, centre_data, centre);
    ssvplan::forward_kinematics(model, data, q);
    for (int c = 0; c < model.capsule_count(); ++c) {
      const double sweep = ssvplan::capsule_sweep_bound(model, centre_data, c, half);
      for (double w : {0.0, 0.37, 1.0}) {  // any point of the axis, not only the end points
        const Eigen::Vector3d at_q = (1 - w) * data.capsules()[c].p0 + w * data.capsules()[c].p1;
        const Eigen::Vector3d at_centre = (1 - w) * centre_data.capsules()[c].p0 + w * centre_data.capsules()[c].p1;
        const double moved = (at_q - at_centre).norm();
        EXPECT_LE(moved, sweep + 1e-12) << "capsule " << model.capsule_name(c) << ", trial " << trial;
        if (sweep > 1e-6) tightest = std::max(tightest, moved / sweep);
      }
    }
  }
  EXPECT_GT(tightest, 0.9);  // one joint turning a little: the chord is nearly the arc
}

// A planar two-link arm folded so that its tip sits near the first axis: the bound is tight for one
// joint, and with both turning it still covers the corners of the box.
TEST(Guard, SweepBoundOfTheFoldedArm) {
  const std::string urdf = R"(<robot name="planar">
    <link name="base"/><link name="l1"/><link name="l2"/>
    <joint name="j0" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
      <limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
    <joint name="j1" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="1 0 0"/>
      <axis xyz="0 0 1"/><limit lower="-3.1" upper="3.1" velocity="1" effort="1"/></joint>
  </robot>)";
  ssvplan::CapsuleSpec tip{"tip", "l2", Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(1, 0, 0), 0.0, true};
  const RobotModel model = RobotModel::from_urdf_string(urdf, "base", "l2", {tip});
  RobotData centre_data(model), data(model);
  JointVector centre(2), half(2), q(2);
  centre << 0.0, 3.0;
  ssvplan::forward_kinematics(model, centre_data, centre);
  const double d0 = centre_data.capsules()[0].p0.norm();  // 2 sin(0.07): the tip is near joint 0's axis
  EXPECT_NEAR(d0, 2.0 * std::sin(0.5 * (M_PI - 3.0)), 1e-12);
  half << 0.0, 1e-3;
  EXPECT_NEAR(ssvplan::capsule_sweep_bound(model, centre_data, 0, half), 1e-3, 1e-15);
  half << 1e-3, 0.0;
  EXPECT_NEAR(ssvplan::capsule_sweep_bound(model, centre_data, 0, half), d0 * 1e-3, 1e-15);
  half << 0.5, 0.1;
  const double sweep = ssvplan::capsule_sweep_bound(model, centre_data, 0, half);
  EXPECT_NEAR(sweep, d0 * 0.5 + 0.1, 1e-15);
  for (double s0 : {-1.0, 1.0})
    for (double s1 : {-1.0, 1.0}) {
      q << centre[0] + s0 * half[0], centre[1] + s1 * half[1];
      ssvplan::forward_kinematics(model, data, q);
      EXPECT_LE((data.capsules()[0].p0 - centre_data.capsules()[0].p0).norm(), sweep + 1e-12);
    }
}

// Random tasks with the bases 900 mm apart, facing each other, starts and goals at least 50 mm apart.
struct Task {
  JointVector start[2];
  JointVector goal[2];
};

// Robots of one cell and the smallest clearance among them.
struct World {
  std::vector<RobotModel> models;
  std::vector<RobotData> data;

  explicit World(std::vector<RobotModel> m) : models(std::move(m)) {
    for (const RobotModel& model : models) data.emplace_back(model);
  }

  double clearance(const std::vector<JointVector>& q) {
    for (std::size_t i = 0; i < q.size(); ++i) ssvplan::forward_kinematics(models[i], data[i], q[i]);
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t a = 0; a < q.size(); ++a)
      for (std::size_t b = a + 1; b < q.size(); ++b) {
        ssvplan::ClearanceResult r;
        if (ssvplan::min_clearance(data[a].capsules(), static_cast<std::size_t>(data[a].capsule_count()),
                                   data[b].capsules(), static_cast<std::size_t>(data[b].capsule_count()),
                                   r) == ssvplan::Result::Ok)
          best = std::min(best, r.clearance);
      }
    return best;
  }
};

// Random joint targets around a forward-reaching pose.
JointVector around_forward(const RobotModel& m, std::mt19937& rng, double spread_rad) {
  const double nominal_deg[6] = {0, -60, 80, 0, 40, 0};
  std::uniform_real_distribution<double> offset(-spread_rad, spread_rad);
  JointVector q(6);
  for (int j = 0; j < 6; ++j)
    q[j] = std::clamp(nominal_deg[j] * M_PI / 180.0 + offset(rng), m.lower()[j], m.upper()[j]);
  return q;
}

std::vector<Task> sample_tasks(int count, unsigned seed) {
  World world({RobotModel::from_description_file(kRobotFile, base(0.0, 0.0)),
               RobotModel::from_description_file(kRobotFile, base(0.9, 180.0))});
  std::mt19937 rng(seed);
  std::vector<Task> tasks;
  while (static_cast<int>(tasks.size()) < count) {
    const RobotModel& a = world.models[0];
    const RobotModel& b = world.models[1];
    Task t{{around_forward(a, rng, 0.9), around_forward(b, rng, 0.9)},
           {around_forward(a, rng, 0.9), around_forward(b, rng, 0.9)}};
    if (world.clearance({t.start[0], t.start[1]}) > 0.05 && world.clearance({t.goal[0], t.goal[1]}) > 0.05)
      tasks.push_back(t);
  }
  return tasks;
}

std::vector<PlannerRobot> task_robots(const Task& t) {
  std::vector<PlannerRobot> robots;
  for (int i = 0; i < 2; ++i) {
    PlannerRobot r{i == 0 ? "A" : "B",
                   RobotModel::from_description_file(kRobotFile, base(0.9 * i, 180.0 * i)),
                   t.start[i],
                   t.goal[i],
                   JointVector::Constant(6, 3.0),
                   JointVector::Constant(6, 15.0),
                   0};
    robots.push_back(std::move(r));
  }
  return robots;
}

struct RunStats {
  double min_committed{std::numeric_limits<double>::infinity()};  ///< over the commanded motion
  double min_braking{std::numeric_limits<double>::infinity()};    ///< over the braking from it
  int braked_tasks{0};
  int finished{0};
};

// Runs a planner for up to `cycles` cycles. After each cycle: the committed motion sampled 16 times
// within the cycle (constant acceleration from (q, qd) to the new state); every `brake_every` cycles,
// all robots braked to rest from the committed state with brake_axis_step, sampled 4 times per cycle.
void run_and_check(World& world, std::vector<PlannerRobot> robots, const PlannerSettings& settings, int cycles,
                   int brake_every, RunStats& stats) {
  Planner planner(std::move(robots), settings);
  const std::size_t n = static_cast<std::size_t>(planner.robot_count());
  const double T = settings.cycle_time_s;
  std::vector<JointVector> q0(n), v0(n), q(n);
  bool braked = false;
  for (int k = 0; k < cycles; ++k) {
    for (std::size_t i = 0; i < n; ++i) {
      q0[i] = planner.position(static_cast<int>(i));
      v0[i] = planner.velocity(static_cast<int>(i));
    }
    const PlannerStatus status = planner.step();
    ASSERT_NE(status, PlannerStatus::ErrorInvalidInput);
    for (std::size_t i = 0; i < n; ++i) braked |= planner.diagnostics().robots[i].braking;
    for (int s = 1; s <= 16; ++s) {
      const double t = T * s / 16.0;
      for (std::size_t i = 0; i < n; ++i) {
        const JointVector u = (planner.velocity(static_cast<int>(i)) - v0[i]) / T;
        q[i] = s == 16 ? planner.position(static_cast<int>(i)) : JointVector(q0[i] + v0[i] * t + 0.5 * t * t * u);
      }
      stats.min_committed = std::min(stats.min_committed, world.clearance(q));
    }
    if (brake_every > 0 && k % brake_every == 0) {
      std::vector<JointVector> x(n), v(n);
      for (std::size_t i = 0; i < n; ++i) {
        x[i] = planner.position(static_cast<int>(i));
        v[i] = planner.velocity(static_cast<int>(i));
      }
      for (bool rest = false; !rest;) {
        rest = true;
        std::vector<JointVector> x1 = x, v1 = v;
        for (std::size_t i = 0; i < n; ++i)
          for (int j = 0; j < x[i].size(); ++j) {
            const ssvplan::AxisFilterOutput o =
                ssvplan::brake_axis_step(x[i][j], v[i][j], T, planner.a_max(static_cast<int>(i))[j]);
            x1[i][j] = o.position;
            v1[i][j] = o.velocity;
            rest = rest && o.velocity == 0.0;
          }
        for (int s = 1; s <= 4; ++s) {
          const double t = T * s / 4.0;
          for (std::size_t i = 0; i < n; ++i) q[i] = x[i] + v[i] * t + 0.5 * t * t * ((v1[i] - v[i]) / T);
          stats.min_braking = std::min(stats.min_braking, world.clearance(q));
        }
        x = x1;
        v = v1;
      }
    }
    if (status == PlannerStatus::Finished) {
      ++stats.finished;
      break;
    }
  }
  stats.braked_tasks += braked;
}

TEST(Guard, RobotsSentStraightAtEachOtherKeepTheMargin) {
  const std::vector<Task> tasks = sample_tasks(60, 3);
  PlannerSettings unguarded;
  unguarded.mode = PlannerMode::None;
  PlannerSettings guarded = unguarded;
  guarded.guard = true;
  guarded.guard_margin_m = 0.01;
  int collide_unguarded = 0;
  RunStats stats;
  for (const Task& task : tasks) {
    std::vector<RobotModel> models;
    for (const PlannerRobot& r : task_robots(task)) models.push_back(r.model);
    World world(models);
    RunStats without;
    run_and_check(world, task_robots(task), unguarded, 400, 0, without);
    collide_unguarded += without.min_committed < 0.0;
    run_and_check(world, task_robots(task), guarded, 400, 4, stats);
  }
  EXPECT_GE(stats.min_committed, guarded.guard_margin_m - 1e-9);
  EXPECT_GE(stats.min_braking, guarded.guard_margin_m - 1e-9);
  // Not vacuous: without the guard a good share collides; with it every one of those needed braking,
  // and the others still finish (None + guard stops short of the rest, which is all it can do).
  EXPECT_GE(collide_unguarded, 10);
  EXPECT_GE(stats.braked_tasks, collide_unguarded);
  EXPECT_GE(stats.finished, static_cast<int>(tasks.size()) - collide_unguarded);
}

// The escape commands some steps the proof at guard_margin_m + guard_escape_m refuses (those that keep
// guard_margin_m and brake to rest no closer than now): the margin must hold all the same, over the motion and
// the braking.
TEST(Guard, TheEscapeKeepsTheMargin) {
  const std::vector<Task> tasks = sample_tasks(60, 3);
  PlannerSettings settings;
  settings.guard = true;
  settings.guard_margin_m = 0.01;
  settings.guard_escape_m = 0.002;
  settings.activation_margin_m = 0.05;
  settings.lookahead_s = 0.2;
  RunStats stats;
  int index = 0;
  for (const Task& task : tasks) {
    std::vector<RobotModel> models;
    for (const PlannerRobot& r : task_robots(task)) models.push_back(r.model);
    World world(models);
    settings.mode = index++ % 2 == 0 ? PlannerMode::None : PlannerMode::Ssv;
    run_and_check(world, task_robots(task), settings, 400, 4, stats);
  }
  EXPECT_GE(stats.min_committed, settings.guard_margin_m - 1e-9);
  EXPECT_GE(stats.min_braking, settings.guard_margin_m - 1e-9);
  EXPECT_GE(stats.braked_tasks, 10);  // not vacuous
}

enum class SentBack { NoConflict, Returned, Stayed, Error };

// Mode none with the guard at 5 mm, with or without a 1 mm escape.
PlannerSettings guarded_none(bool escape) {
  PlannerSettings settings;
  settings.mode = PlannerMode::None;
  settings.guard = true;
  settings.guard_margin_m = 0.005;
  settings.guard_escape_m = escape ? 0.001 : 0.0;
  return settings;
}

// Steps `planner` (mode none) up to 500 cycles towards its goals. If the guard braked a robot on the way
// and the goals were not reached, sends every robot back to `starts` and steps up to 1000 cycles, with
// `clearance()` (of the planner's positions) lowering `closest` at each.
template <class Clearance>
SentBack brake_then_send_back(Planner& planner, const JointVector* starts, Clearance clearance, double& closest) {
  bool braked = false;
  PlannerStatus status = PlannerStatus::Ok;
  for (int k = 0; k < 500 && status != PlannerStatus::Finished; ++k) {
    status = planner.step();
    for (int i = 0; i < planner.robot_count(); ++i)
      braked = braked || planner.diagnostics().robots[static_cast<std::size_t>(i)].braking;
  }
  if (!braked || status == PlannerStatus::Finished) return SentBack::NoConflict;
  for (int i = 0; i < planner.robot_count(); ++i)
    if (planner.set_goal(i, starts[i]) != PlannerStatus::Ok) return SentBack::Error;
  status = PlannerStatus::Ok;
  for (int k = 0; k < 1000 && status != PlannerStatus::Finished; ++k) {
    status = planner.step();
    if (status == PlannerStatus::ErrorInvalidInput) return SentBack::Error;
    closest = std::min(closest, clearance());
  }
  return status == PlannerStatus::Finished ? SentBack::Returned : SentBack::Stayed;
}

// Two robots sent straight at each other (mode none) are braked by the guard; then each is sent back to
// its start, straight away from the other. Without the escape most stay where they were braked, at the
// margin, for ever (no braking proof from a state at the margin succeeds): 4 of the 16 here, the others
// were braked with room to spare. With it every one returns, and the margin holds on the way (checked at
// every cycle).
TEST(Guard, TheEscapeFreesRobotsBrakedAtTheMargin) {
  const std::vector<Task> tasks = sample_tasks(60, 3);
  int braked = 0;
  int returned[2] = {0, 0};
  double closest = std::numeric_limits<double>::infinity();
  for (const Task& task : tasks) {
    for (int with_escape = 0; with_escape < 2; ++with_escape) {
      const PlannerSettings settings = guarded_none(with_escape != 0);
      std::vector<RobotModel> models;
      for (const PlannerRobot& r : task_robots(task)) models.push_back(r.model);
      World world(models);
      Planner planner(task_robots(task), settings);
      const SentBack outcome = brake_then_send_back(
          planner, task.start,
          [&] {
            return world.clearance({planner.position(0), planner.position(1)});
          },
          closest);
      ASSERT_NE(outcome, SentBack::Error);
      if (outcome == SentBack::NoConflict) break;  // not this test's case
      braked += with_escape;
      returned[with_escape] += outcome == SentBack::Returned;
    }
  }
  EXPECT_GE(braked, 10);
  EXPECT_EQ(returned[1], braked);
  EXPECT_LE(returned[0], braked - 3);
  EXPECT_GE(closest, 0.005 - 1e-9);
}

// n robots around a circle, facing its centre.
std::vector<RobotModel> circle_cell(int n, double radius) {
  std::vector<RobotModel> models;
  for (int i = 0; i < n; ++i) {
    const double angle = 2.0 * M_PI * i / n;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = Eigen::Vector3d(radius * std::cos(angle), radius * std::sin(angle), 0.0);
    pose.linear() = Eigen::AngleAxisd(angle + M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    models.push_back(RobotModel::from_description_file(kRobotFile, pose));
  }
  return models;
}

std::vector<PlannerRobot> cell_robots(const std::vector<RobotModel>& models, const std::vector<JointVector>& start,
                                      const std::vector<JointVector>& goal) {
  std::vector<PlannerRobot> robots;
  for (std::size_t i = 0; i < models.size(); ++i)
    robots.push_back(PlannerRobot{"R" + std::to_string(i), models[i], start[i], goal[i],
                                  JointVector::Constant(models[i].dof(), 3.0),
                                  JointVector::Constant(models[i].dof(), 15.0), 0});
  return robots;
}

// The same for a robot and an obstacle: one robot driven (mode none) at a sphere on the way from its start
// to its goal is braked by the guard, then sent back to its start. Here 26 of 37 return without the escape
// and 32 with it. Of the other 5, two have a way back that comes closer than the margin (mode none cannot
// go round), and three a way back whose first steps come closer (each joint at its own pace leaves the
// straight line), which the escape refuses: it lets a robot leave only towards a rest no closer.
TEST(Guard, TheEscapeFreesARobotBrakedAtAnObstacle) {
  const std::vector<Task> tasks = sample_tasks(80, 5);
  int braked = 0;
  int returned[2] = {0, 0};
  double closest = std::numeric_limits<double>::infinity();
  for (const Task& task : tasks) {
    const RobotModel model = RobotModel::from_description_file(kRobotFile, base(0.0, 0.0));
    RobotData data(model);
    ssvplan::forward_kinematics(model, data, task.start[0]);
    const Eigen::Vector3d from = data.tool_pose().translation();
    ssvplan::forward_kinematics(model, data, task.goal[0]);
    const Eigen::Vector3d to = data.tool_pose().translation();
    const ssvplan::Obstacle sphere = ssvplan::Obstacle::sphere(0.5 * (from + to), 0.04);
    if ((to - from).norm() < 0.3) continue;
    const auto clear_at = [&](const JointVector& q) {
      ssvplan::forward_kinematics(model, data, q);
      double c = std::numeric_limits<double>::infinity();
      for (int k = 0; k < data.capsule_count(); ++k)
        c = std::min(c, ssvplan::capsule_obstacle_clearance(data.capsules()[k], sphere).clearance);
      return c;
    };
    if (clear_at(task.start[0]) < 0.02 || clear_at(task.goal[0]) < 0.02) continue;
    for (int with_escape = 0; with_escape < 2; ++with_escape) {
      const PlannerSettings settings = guarded_none(with_escape != 0);
      std::vector<PlannerRobot> robots = task_robots(task);
      robots.pop_back();
      Planner planner(std::move(robots), settings, {ssvplan::NamedObstacle{"sphere", sphere}});
      const SentBack outcome = brake_then_send_back(
          planner, task.start, [&] { return clear_at(planner.position(0)); }, closest);
      ASSERT_NE(outcome, SentBack::Error);
      if (outcome == SentBack::NoConflict) break;  // not on the way: not this test's case
      braked += with_escape;
      returned[with_escape] += outcome == SentBack::Returned;
    }
  }
  std::printf("braked %d, returned without / with the escape: %d / %d\n", braked, returned[0], returned[1]);
  EXPECT_GE(braked, 10);
  EXPECT_GE(returned[1], returned[0] + 4);
  EXPECT_GE(5 * returned[1], 4 * braked);
  EXPECT_GE(closest, 0.005 - 1e-9);
}

// Three and four robots crowded around a circle (every robot in two or three pairs, so braking for one
// pair is checked again against the others), mode none and ssv, with the full and a one-evaluation budget.
TEST(Guard, CrowdedCellsKeepTheMarginPairwise) {
  std::mt19937 rng(8);
  RunStats stats;
  int tasks = 0;
  for (int tries = 0; tasks < 60 && tries < 100000; ++tries) {
    const int n = 3 + tries % 2;
    World world(circle_cell(n, n == 3 ? 0.5 : 0.6));
    std::vector<JointVector> start, goal;
    for (const RobotModel& m : world.models) start.push_back(around_forward(m, rng, 1.4));
    for (const RobotModel& m : world.models) goal.push_back(around_forward(m, rng, 1.4));
    if (world.clearance(start) < 0.01 || world.clearance(goal) < 0.01) continue;
    ++tasks;
    PlannerSettings settings;
    settings.mode = tasks % 3 == 0 ? PlannerMode::Ssv : PlannerMode::None;
    settings.activation_margin_m = 0.05;
    settings.lookahead_s = 0.2;
    settings.guard = true;
    settings.guard_margin_m = 0.002;
    settings.guard_max_evaluations = tasks % 4 == 0 ? 1 : 12;
    settings.guard_escape_m = tasks % 5 < 2 ? 0.001 : 0.0;
    run_and_check(world, cell_robots(world.models, start, goal), settings, 300, 3, stats);
  }
  EXPECT_EQ(tasks, 60);
  EXPECT_GE(stats.min_committed, 0.002 - 1e-9);
  EXPECT_GE(stats.min_braking, 0.002 - 1e-9);
  EXPECT_GE(stats.braked_tasks, 20);  // not vacuous: the guard had to act
}

// A random serial chain: fixed, revolute (random axis through a random point) and prismatic joints,
// capsules on random links including the base, and a tool capsule. With `coordinate_axes`, every joint
// axis is +-x, +-y or +-z through its frame's origin and half the origins have no rotation: the
// fast paths of chain_forward and capsule_sweep_bounds (URDF chains like the KR6's).
RobotModel random_chain(std::mt19937& rng, const Eigen::Isometry3d& base_pose, bool coordinate_axes = false) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const auto vec = [&](double scale) { return Eigen::Vector3d(scale * u(rng), scale * u(rng), scale * u(rng)); };
  ssvplan::KinematicChain chain;
  std::vector<std::string> joints, links;
  std::vector<double> lo, hi;
  const int segments = 3 + std::uniform_int_distribution<int>(0, 5)(rng);
  for (int i = 0; i < segments; ++i) {
    ssvplan::ChainSegment s;
    s.origin.translation() = vec(0.4);
    s.origin.linear() = Eigen::AngleAxisd(3.0 * u(rng), vec(1.0).normalized()).toRotationMatrix();
    const int type = std::uniform_int_distribution<int>(0, 2)(rng);
    s.type = type == 0 ? ssvplan::JointType::Fixed
                       : (type == 1 ? ssvplan::JointType::Revolute : ssvplan::JointType::Prismatic);
    s.axis = vec(1.0).normalized();
    s.axis_point = type == 1 ? vec(0.5) : Eigen::Vector3d::Zero();
    if (coordinate_axes) {
      const int k = std::uniform_int_distribution<int>(0, 2)(rng);
      s.axis = Eigen::Vector3d::Unit(k) * (u(rng) < 0.0 ? -1.0 : 1.0);
      s.axis_point.setZero();
      if (u(rng) < 0.0) s.origin.linear().setIdentity();
    }
    chain.add_segment(s);
    links.push_back("l" + std::to_string(i));
    if (type != 0) {
      joints.push_back("j" + std::to_string(joints.size()));
      lo.push_back(type == 1 ? -3.0 : -0.5);
      hi.push_back(type == 1 ? 3.0 : 0.5);
    }
  }
  if (joints.empty()) {  // at least one joint
    ssvplan::ChainSegment s;
    s.type = ssvplan::JointType::Revolute;
    s.axis_point = Eigen::Vector3d(0.3, 0.1, 0.0);
    chain.add_segment(s);
    links.push_back("lx");
    joints.push_back("jx");
    lo.push_back(-3.0);
    hi.push_back(3.0);
  }
  std::vector<ssvplan::CapsuleSpec> capsules;
  const int count = 2 + std::uniform_int_distribution<int>(0, 5)(rng);
  for (int c = 0; c < count; ++c) {
    const int link = std::uniform_int_distribution<int>(-1, static_cast<int>(links.size()) - 1)(rng);
    capsules.push_back(ssvplan::CapsuleSpec{"c" + std::to_string(c),
                                            link < 0 ? "base" : links[static_cast<std::size_t>(link)], vec(0.3),
                                            vec(0.3), 0.05, true});
  }
  const int dof = static_cast<int>(joints.size());
  JointVector lower(dof), upper(dof), v_max = JointVector::Constant(dof, 3.0);  // above the 2 rad/s the tests run at
  for (int j = 0; j < dof; ++j) {
    lower[j] = lo[static_cast<std::size_t>(j)];
    upper[j] = hi[static_cast<std::size_t>(j)];
  }
  RobotModel model("random", chain, "base", links.back(), joints, links, lower, upper, v_max, capsules, base_pose);
  model.set_tool_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d(0.1, 0.2, 0.3), 0.02);
  return model;
}

TEST(Guard, BrakePositionWithItsCycleCountIsTheSameBitForBit) {
  // The guard forms each joint's braking cycles once per state and passes them in.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> velocity(-4.0, 4.0), accel(0.5, 30.0), period(0.0005, 0.01);
  for (int trial = 0; trial < 2000; ++trial) {
    const double v0 = trial % 50 == 0 ? 0.0 : velocity(rng), a = accel(rng), T = period(rng);
    const int total = ssvplan::brake_axis_cycles(v0, T, a);
    for (int n = -1; n <= total + 3; ++n)
      EXPECT_EQ(ssvplan::brake_axis_position(0.7, v0, T, a, n, total), ssvplan::brake_axis_position(0.7, v0, T, a, n))
          << "v0 = " << v0 << ", n = " << n;
  }
}

TEST(Guard, FramesAndPlacedCapsulesAreForwardKinematicsBitForBit) {
  // The guard's box FK: forward_kinematics_frames (all frames, or those up to the last capsule's) and
  // place_capsule for some capsules give forward_kinematics's frames and capsules exactly, and a RobotData
  // whose cos/sin cache holds other angles (some joints repeated) gives the same as a fresh one.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int repeated = 0;
  for (int m = 0; m < 200; ++m) {
    const RobotModel model = random_chain(rng, Eigen::Isometry3d::Identity(), m % 2 == 1);
    RobotData reference(model), frames_only(model), capsule_frames(model), warm(model);
    const int n = model.dof();
    JointVector previous(n);
    for (int trial = 0; trial < 20; ++trial) {
      JointVector q(n);
      for (int j = 0; j < n; ++j) {
        const bool keep = trial > 0 && unit(rng) < 0.5;  // a joint at rest: the same angle as last time
        q[j] = keep ? previous[j] : model.lower()[j] + unit(rng) * (model.upper()[j] - model.lower()[j]);
        repeated += keep ? 1 : 0;
      }
      previous = q;
      RobotData fresh(model);
      ASSERT_EQ(ssvplan::forward_kinematics(model, fresh, q), ssvplan::Result::Ok);
      ASSERT_EQ(ssvplan::forward_kinematics(model, warm, q), ssvplan::Result::Ok);
      ASSERT_EQ(ssvplan::forward_kinematics_frames(model, frames_only, q), ssvplan::Result::Ok);
      ASSERT_EQ(ssvplan::forward_kinematics_frames(model, capsule_frames, q, true), ssvplan::Result::Ok);
      int last_frame = -1;
      for (int k = 0; k < model.capsule_count(); ++k) {
        last_frame = std::max(last_frame, model.capsule_frame(k));
        ssvplan::place_capsule(model, frames_only, k);
        if ((k + trial) % 2 == 0) ssvplan::place_capsule(model, capsule_frames, k);
      }
      for (int i = 0; i < model.chain().segment_count(); ++i) {
        EXPECT_TRUE(warm.segment_frame(i).matrix() == fresh.segment_frame(i).matrix()) << "chain " << m;
        EXPECT_TRUE(frames_only.segment_frame(i).matrix() == fresh.segment_frame(i).matrix()) << "chain " << m;
        if (i <= last_frame) {
          EXPECT_TRUE(capsule_frames.segment_frame(i).matrix() == fresh.segment_frame(i).matrix()) << "chain " << m;
        }
      }
      EXPECT_TRUE(frames_only.tool_pose().matrix() == fresh.tool_pose().matrix());
      EXPECT_EQ(capsule_frames.capsule_count(), fresh.capsule_count());
      for (int k = 0; k < model.capsule_count(); ++k) {
        const ssvplan::Capsule& expected = fresh.capsules()[k];
        for (const RobotData* d : {&warm, &frames_only, &capsule_frames}) {
          if (d == &capsule_frames && (k + trial) % 2 != 0) continue;
          EXPECT_TRUE(d->capsules()[k].p0 == expected.p0 && d->capsules()[k].p1 == expected.p1 &&
                      d->capsules()[k].radius == expected.radius)
              << "chain " << m << ", capsule " << k;
        }
      }
    }
  }
  EXPECT_GT(repeated, 1000);  // the cache was hit
}

TEST(Guard, SweepBoundCoversRandomChains) {
  std::mt19937 rng(123);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  double tightest = 0.0;
  for (int m = 0; m < 200; ++m) {
    const RobotModel model = random_chain(rng, Eigen::Isometry3d::Identity(), m % 2 == 1);
    RobotData centre_data(model), data(model), reference_data(model);
    const int n = model.dof();
    for (int trial = 0; trial < 100; ++trial) {
      JointVector centre(n), half(n), q(n), reference(n), far(n);
      for (int j = 0; j < n; ++j) {
        half[j] = (trial % 2 ? 1.5 : 0.1) * unit(rng);
        centre[j] = model.lower()[j] + unit(rng) * (model.upper()[j] - model.lower()[j]);
        const double lo = centre[j] - half[j], hi = centre[j] + half[j];
        q[j] = trial % 3 == 0 ? (unit(rng) < 0.5 ? lo : hi) : lo + unit(rng) * (hi - lo);
        reference[j] = lo + unit(rng) * (hi - lo);  // the far-face form, from any point of the box
        far[j] = std::max(hi - reference[j], reference[j] - lo);
      }
      ssvplan::forward_kinematics(model, centre_data, centre);
      ssvplan::forward_kinematics(model, data, q);
      ssvplan::forward_kinematics(model, reference_data, reference);
      // The batch form (every capsule at once, or the selected ones) is the same bound bit for bit.
      std::array<double, ssvplan::kMaxCapsules> all{}, selected{};
      std::array<bool, ssvplan::kMaxCapsules> needed{};
      for (int c = 0; c < model.capsule_count(); ++c) needed[static_cast<std::size_t>(c)] = (c + trial) % 2 == 0;
      selected.fill(-1.0);
      ssvplan::capsule_sweep_bounds(model, centre_data, half, all.data());
      ssvplan::capsule_sweep_bounds(model, centre_data, half, selected.data(), needed.data());
      for (int c = 0; c < model.capsule_count(); ++c) {
        const double bound = ssvplan::capsule_sweep_bound(model, centre_data, c, half);
        const double from_reference = ssvplan::capsule_sweep_bound(model, reference_data, c, far);
        EXPECT_EQ(all[static_cast<std::size_t>(c)], bound) << "chain " << m << ", capsule " << c;
        EXPECT_EQ(selected[static_cast<std::size_t>(c)], needed[static_cast<std::size_t>(c)] ? bound : -1.0);
        for (double w : {0.0, 0.5, 0.81, 1.0}) {
          const auto point = [&](const RobotData& d) {
            return Eigen::Vector3d((1 - w) * d.capsules()[c].p0 + w * d.capsules()[c].p1);
          };
          EXPECT_LE((point(data) - point(centre_data)).norm(), bound + 1e-12) << "chain " << m << ", capsule " << c;
          EXPECT_LE((point(data) - point(reference_data)).norm(), from_reference + 1e-12)
              << "chain " << m << ", capsule " << c;
          if (bound > 1e-9) tightest = std::max(tightest, (point(data) - point(centre_data)).norm() / bound);
        }
      }
    }
  }
  EXPECT_GT(tightest, 0.99);
}

TEST(Guard, RandomChainsKeepTheMargin) {
  std::mt19937 rng(99);
  RunStats stats;
  int tasks = 0;
  for (int tries = 0; tasks < 40 && tries < 100000; ++tries) {
    const int n = 2 + (tries % 3 == 0 ? 1 : 0);
    std::vector<RobotModel> models;
    for (int i = 0; i < n; ++i) {
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.translation() = Eigen::Vector3d(0.6 * i, 0.3 * (i % 2), 0.0);
      models.push_back(random_chain(rng, pose));
    }
    World world(models);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    std::vector<JointVector> start, goal;
    for (const RobotModel& m : models)
      for (std::vector<JointVector>* target : {&start, &goal}) {
        JointVector q(m.dof());
        for (int j = 0; j < m.dof(); ++j) q[j] = m.lower()[j] + unit(rng) * (m.upper()[j] - m.lower()[j]);
        target->push_back(q);
      }
    if (world.clearance(start) < 0.03 || world.clearance(goal) < 0.03) continue;
    ++tasks;
    std::vector<PlannerRobot> robots;
    for (std::size_t i = 0; i < models.size(); ++i)
      robots.push_back(PlannerRobot{"R" + std::to_string(i), models[i], start[i], goal[i],
                                    JointVector::Constant(models[i].dof(), 2.0),
                                    JointVector::Constant(models[i].dof(), 10.0), 0});
    PlannerSettings settings;
    settings.mode = PlannerMode::None;
    settings.guard = true;
    settings.guard_margin_m = 0.01;
    settings.guard_max_evaluations = tasks % 2 ? 12 : 2;
    run_and_check(world, std::move(robots), settings, 300, 3, stats);
  }
  EXPECT_EQ(tasks, 40);
  EXPECT_GE(stats.min_committed, 0.01 - 1e-9);
  EXPECT_GE(stats.min_braking, 0.01 - 1e-9);
  EXPECT_GE(stats.braked_tasks, 10);
}

TEST(Guard, SsvWithTheGuardKeepsTheMarginAndStaysAllocationFree) {
  const std::vector<Task> tasks = sample_tasks(20, 5);
  PlannerSettings settings;
  settings.activation_margin_m = 0.05;
  settings.lookahead_s = 0.2;
  settings.max_via_length_m = 0.05;
  settings.deadlock_swap_s = 0.5;
  settings.slide_length_m = 0.02;
  settings.priority_rule = ssvplan::PriorityRule::TaskThenGoalBlockingThenGoalDistance;
  settings.guard = true;
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    Planner planner(task_robots(tasks[i]), settings);
    const long before = g_allocations.load();
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 600; ++k) {
      // A new goal half way (re-measures goal blocking, also without allocating): B heads back.
      if (k == 300) {
        EXPECT_EQ(planner.set_goal(1, tasks[i].start[1]), PlannerStatus::Ok);
      }
      planner.step();
      best = std::min(best, planner.diagnostics().min_clearance_m);
      EXPECT_LE(planner.diagnostics().guard_evaluations, 3 * settings.guard_max_evaluations + 8);
    }
    EXPECT_EQ(g_allocations.load() - before, 0) << "task " << i;  // operator new and malloc
    EXPECT_GE(best, settings.guard_margin_m - 1e-9) << "task " << i;
  }
}

// The guard starts each proof from the intervals of the same proof's last success, or the frontier where it
// failed (prove_intervals): what a run did before must not leak into a run after reset(). The runs start
// where two robots of a task came within 40 mm of each other, so that the first proofs after reset() split
// intervals, where a partition kept from before would change their evaluations.
TEST(Guard, ARunAfterResetDoesNotDependOnTheProofsBeforeIt) {
  const std::vector<Task> tasks = sample_tasks(24, 7);
  PlannerSettings settings = PlannerSettings::preset("recommended");
  settings.coordination = false;  // its worker's timing is not part of a reproducible run
  int checked = 0;
  int proved_early = 0;
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    std::vector<JointVector> near(2);
    {
      Planner approach(task_robots(tasks[i]), settings);
      for (int k = 0; k < 400 && near[0].size() == 0; ++k) {
        if (approach.step() == PlannerStatus::Finished) break;
        if (approach.diagnostics().min_clearance_m < 0.04)
          for (int r = 0; r < 2; ++r) near[static_cast<std::size_t>(r)] = approach.position(r);
      }
    }
    if (near[0].size() == 0) continue;  // this task's robots never came that close
    Task close = tasks[i];
    close.start[0] = near[0];
    close.start[1] = near[1];
    const auto run = [&](Planner& planner, std::vector<double>& positions, std::vector<int>& evaluations) {
      for (int k = 0; k < 300; ++k) {
        if (planner.step() == PlannerStatus::Finished) break;
        for (int r = 0; r < planner.robot_count(); ++r)
          for (Eigen::Index j = 0; j < planner.position(r).size(); ++j) positions.push_back(planner.position(r)[j]);
        evaluations.push_back(planner.diagnostics().guard_evaluations);
      }
    };
    Planner fresh(task_robots(close), settings);
    std::vector<double> positions_fresh;
    std::vector<int> evaluations_fresh;
    run(fresh, positions_fresh, evaluations_fresh);
    // Part of a run leaves its proofs behind; then reset() and the whole run again.
    Planner used(task_robots(close), settings);
    for (int k = 0; k < 60; ++k) used.step();
    used.reset();
    std::vector<double> positions_used;
    std::vector<int> evaluations_used;
    run(used, positions_used, evaluations_used);
    EXPECT_EQ(positions_used, positions_fresh) << "task " << i;
    EXPECT_EQ(evaluations_used, evaluations_fresh) << "task " << i;
    ++checked;
    for (std::size_t k = 0; k < std::min<std::size_t>(30, evaluations_fresh.size()); ++k)
      proved_early += evaluations_fresh[k] > 1;
  }
  EXPECT_GE(checked, 5);
  EXPECT_GE(proved_early, 5);  // not vacuous: proofs that split intervals right after the start
}

TEST(Guard, InvalidSettingsAreRefused) {
  const std::vector<Task> tasks = sample_tasks(1, 1);
  PlannerSettings margin;
  margin.guard_margin_m = -0.01;
  EXPECT_THROW(Planner(task_robots(tasks[0]), margin), std::invalid_argument);
  PlannerSettings evaluations;
  evaluations.guard_max_evaluations = 0;
  EXPECT_THROW(Planner(task_robots(tasks[0]), evaluations), std::invalid_argument);
  for (const double escape :
       {-1e-4, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    PlannerSettings bad;
    bad.guard_escape_m = escape;
    EXPECT_THROW(Planner(task_robots(tasks[0]), bad), std::invalid_argument);
  }
  // The escape raises the margin robots brake at: it too must stay below d_act.
  PlannerSettings raised = PlannerSettings::preset("recommended");
  raised.guard_escape_m = raised.activation_margin_m;
  try {
    Planner planner(task_robots(tasks[0]), raised);
    ADD_FAILURE() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("guard_margin_m + guard_escape_m"), std::string::npos) << error.what();
  }
  // The paper's d_act = 0 with the guard on: the guard would stop the robots before ssv reacts.
  PlannerSettings late;
  late.guard = true;
  try {
    Planner planner(task_robots(tasks[0]), late);
    ADD_FAILURE() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("must be below activation_margin_m"), std::string::npos) << error.what();
  }
  late.mode = PlannerMode::None;  // nothing to react there: allowed
  EXPECT_NO_THROW(Planner(task_robots(tasks[0]), late));
  // A start closer than the margin: the guard could only hold the robots there.
  PlannerSettings wide = late;
  wide.guard_margin_m = 10.0;
  try {
    Planner planner(task_robots(tasks[0]), wide);
    ADD_FAILURE() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("robot 0 'A' and robot 1 'B' start"), std::string::npos) << error.what();
  }
  // More evaluations than the fixed interval stack holds; braking that takes more cycles than it counts.
  PlannerSettings many = late;
  many.guard_max_evaluations = ssvplan::kMaxGuardEvaluations + 1;
  EXPECT_THROW(Planner(task_robots(tasks[0]), many), std::invalid_argument);
  auto slow_brakes = task_robots(tasks[0]);
  slow_brakes[1].a_max = JointVector::Constant(6, 1e-6);
  try {
    Planner planner(std::move(slow_brakes), late);
    ADD_FAILURE() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("robot 1 'B': braking joint 0"), std::string::npos) << error.what();
  }
}

}  // namespace
