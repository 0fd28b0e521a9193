// The safety guard: the braking law and its closed form, the swept bound it rests on (checked against
// brute-force FK), and the guarantee itself: robots sent straight at each other (mode None) never come
// closer than guard_margin_m at any instant, sampled densely between cycles, while without the guard the
// same tasks collide.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "ssvplan/planner.hpp"
#include "ssvplan/swept_bound.hpp"

#include "allocation_counter.hpp"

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

const std::string kRobotFile = std::string(SSVPLAN_DATA_DIR) + "/robots/kr6r700sixx.toml";

Eigen::Isometry3d base(double x, double yaw_deg) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(x, 0.0, 0.0);
  pose.linear() = Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return pose;
}

TEST(Guard, BrakeClosedFormMatchesTheSteps) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> velocity(-4.0, 4.0), accel(0.5, 30.0), period(0.0005, 0.01);
  for (int trial = 0; trial < 2000; ++trial) {
    const double v0 = trial == 0 ? 0.0 : velocity(rng);
    const double a = accel(rng);
    const double T = period(rng);
    const int cycles = ssvplan::brake_axis_cycles(v0, T, a);
    double x = 0.3;
    double v = v0;
    for (int n = 1; n <= cycles + 2; ++n) {
      const ssvplan::AxisFilterOutput out = ssvplan::brake_axis_step(x, v, T, a);
      EXPECT_LE(std::abs(out.acceleration), a * (1.0 + 1e-12));
      EXPECT_TRUE(out.velocity == 0.0 || std::signbit(out.velocity) == std::signbit(v0)) << "braking reverses";
      x = out.position;
      v = out.velocity;
      EXPECT_NEAR(x, ssvplan::brake_axis_position(0.3, v0, T, a, n), 1e-12) << "n = " << n;
      EXPECT_EQ(v == 0.0, n >= cycles) << "v0 = " << v0 << ", n = " << n << ", cycles = " << cycles;
    }
    // Continuous braking stops within v^2 / 2a; the discrete law within one more cycle's travel.
    EXPECT_LE(std::abs(x - 0.3), v0 * v0 / (2.0 * a) + std::abs(v0) * T + 1e-12);
  }
}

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

std::vector<Task> sample_tasks(int count, unsigned seed) {
  const RobotModel a = RobotModel::from_description_file(kRobotFile, base(0.0, 0.0));
  const RobotModel b = RobotModel::from_description_file(kRobotFile, base(0.9, 180.0));
  RobotData da(a), db(b);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> offset(-0.9, 0.9);
  const double nominal_deg[6] = {0, -60, 80, 0, 40, 0};
  const auto random_q = [&](const RobotModel& m) {
    JointVector q(6);
    for (int j = 0; j < 6; ++j)
      q[j] = std::clamp(nominal_deg[j] * M_PI / 180.0 + offset(rng), m.lower()[j], m.upper()[j]);
    return q;
  };
  const auto clearance = [&](const JointVector& qa, const JointVector& qb) {
    ssvplan::forward_kinematics(a, da, qa);
    ssvplan::forward_kinematics(b, db, qb);
    ssvplan::ClearanceResult r;
    ssvplan::min_clearance(da.checked_capsules(), static_cast<std::size_t>(da.checked_capsule_count()),
                           db.checked_capsules(), static_cast<std::size_t>(db.checked_capsule_count()), r);
    return r.clearance;
  };
  std::vector<Task> tasks;
  while (static_cast<int>(tasks.size()) < count) {
    Task t{{random_q(a), random_q(b)}, {random_q(a), random_q(b)}};
    if (clearance(t.start[0], t.start[1]) > 0.05 && clearance(t.goal[0], t.goal[1]) > 0.05) tasks.push_back(t);
  }
  return tasks;
}

std::vector<PlannerRobot> task_robots(const Task& t) {
  std::vector<PlannerRobot> robots;
  for (int i = 0; i < 2; ++i) {
    PlannerRobot r{i == 0 ? "A" : "B", RobotModel::from_description_file(kRobotFile, base(0.9 * i, 180.0 * i)),
                   t.start[i], t.goal[i], JointVector::Constant(6, 3.0), JointVector::Constant(6, 15.0), 0};
    robots.push_back(std::move(r));
  }
  return robots;
}

// Clearance over a run, sampled at 8 points of every cycle (linear in joint space between the commanded
// states, which the guard's joint boxes contain).
double densely_sampled_min_clearance(const Task& task, const PlannerSettings& settings, int cycles,
                                     bool* finished, int* braking_cycles) {
  Planner planner(task_robots(task), settings);
  RobotData da(planner.model(0)), db(planner.model(1));
  JointVector previous[2] = {planner.position(0), planner.position(1)};
  double best = std::numeric_limits<double>::infinity();
  *finished = false;
  *braking_cycles = 0;
  for (int k = 0; k < cycles; ++k) {
    const PlannerStatus status = planner.step();
    EXPECT_NE(status, PlannerStatus::ErrorInvalidInput);
    *braking_cycles += planner.diagnostics().robots[0].braking || planner.diagnostics().robots[1].braking;
    for (int s = 1; s <= 8; ++s) {
      const double w = s / 8.0;
      ssvplan::forward_kinematics(planner.model(0), da, JointVector((1 - w) * previous[0] + w * planner.position(0)));
      ssvplan::forward_kinematics(planner.model(1), db, JointVector((1 - w) * previous[1] + w * planner.position(1)));
      ssvplan::ClearanceResult r;
      ssvplan::min_clearance(da.checked_capsules(), static_cast<std::size_t>(da.checked_capsule_count()),
                             db.checked_capsules(), static_cast<std::size_t>(db.checked_capsule_count()), r);
      best = std::min(best, r.clearance);
    }
    previous[0] = planner.position(0);
    previous[1] = planner.position(1);
    if (status == PlannerStatus::Finished) {
      *finished = true;
      break;
    }
  }
  return best;
}

TEST(Guard, RobotsSentStraightAtEachOtherKeepTheMargin) {
  const std::vector<Task> tasks = sample_tasks(60, 3);
  PlannerSettings unguarded;
  unguarded.mode = PlannerMode::None;
  PlannerSettings guarded = unguarded;
  guarded.guard = true;
  guarded.guard_margin_m = 0.01;
  int collide_unguarded = 0, finished_guarded = 0, braked = 0;
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    bool finished = false;
    int braking = 0;
    collide_unguarded += densely_sampled_min_clearance(tasks[i], unguarded, 400, &finished, &braking) < 0.0;
    const double guarded_min = densely_sampled_min_clearance(tasks[i], guarded, 400, &finished, &braking);
    EXPECT_GE(guarded_min, guarded.guard_margin_m - 1e-9) << "task " << i;
    finished_guarded += finished;
    braked += braking > 0;
  }
  // Not vacuous: without the guard a good share collides, with it most tasks still finish (the others
  // stop short of each other, which is what None + guard can do).
  std::printf("collide %d finished %d braked %d of %zu\n", collide_unguarded, finished_guarded, braked, tasks.size());
  EXPECT_GE(collide_unguarded, 10);
  EXPECT_GE(braked, collide_unguarded);
  EXPECT_GE(finished_guarded, static_cast<int>(tasks.size()) - collide_unguarded);
}

// Three robots around a circle of 650 mm radius, facing its centre, all sent straight to random goals
// (mode None): every robot is in two pairs, so braking for one pair must be checked again against the
// other.
TEST(Guard, ThreeRobotsKeepTheMarginPairwise) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> offset(-0.9, 0.9);
  const double nominal_deg[6] = {0, -60, 80, 0, 40, 0};
  std::vector<RobotModel> models;
  for (int i = 0; i < 3; ++i) {
    const double angle = 2.0 * M_PI * i / 3.0;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = Eigen::Vector3d(0.65 * std::cos(angle), 0.65 * std::sin(angle), 0.0);
    pose.linear() = Eigen::AngleAxisd(angle + M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    models.push_back(RobotModel::from_description_file(kRobotFile, pose));
  }
  std::vector<RobotData> data;
  for (const RobotModel& m : models) data.emplace_back(m);
  const auto random_q = [&](const RobotModel& m) {
    JointVector q(6);
    for (int j = 0; j < 6; ++j)
      q[j] = std::clamp(nominal_deg[j] * M_PI / 180.0 + offset(rng), m.lower()[j], m.upper()[j]);
    return q;
  };
  const auto clearance = [&](int a, int b, const JointVector& qa, const JointVector& qb) {
    ssvplan::forward_kinematics(models[static_cast<std::size_t>(a)], data[static_cast<std::size_t>(a)], qa);
    ssvplan::forward_kinematics(models[static_cast<std::size_t>(b)], data[static_cast<std::size_t>(b)], qb);
    const RobotData& da = data[static_cast<std::size_t>(a)];
    const RobotData& db = data[static_cast<std::size_t>(b)];
    ssvplan::ClearanceResult r;
    ssvplan::min_clearance(da.checked_capsules(), static_cast<std::size_t>(da.checked_capsule_count()),
                           db.checked_capsules(), static_cast<std::size_t>(db.checked_capsule_count()), r);
    return r.clearance;
  };
  const auto apart = [&](const std::vector<JointVector>& q) {
    for (int a = 0; a < 3; ++a)
      for (int b = a + 1; b < 3; ++b)
        if (clearance(a, b, q[static_cast<std::size_t>(a)], q[static_cast<std::size_t>(b)]) < 0.05) return false;
    return true;
  };
  PlannerSettings settings;
  settings.mode = PlannerMode::None;
  settings.guard = true;
  settings.guard_margin_m = 0.01;
  int tasks = 0, braked = 0;
  while (tasks < 25) {
    std::vector<JointVector> start, goal;
    for (const RobotModel& m : models) start.push_back(random_q(m));
    for (const RobotModel& m : models) goal.push_back(random_q(m));
    if (!apart(start) || !apart(goal)) continue;
    ++tasks;
    std::vector<PlannerRobot> robots;
    for (std::size_t i = 0; i < 3; ++i)
      robots.push_back(PlannerRobot{"R" + std::to_string(i), models[i], start[i], goal[i],
                                    JointVector::Constant(6, 3.0), JointVector::Constant(6, 15.0), 0});
    Planner planner(std::move(robots), settings);
    std::vector<JointVector> previous = start;
    bool any_braking = false;
    for (int k = 0; k < 300; ++k) {
      ASSERT_NE(planner.step(), PlannerStatus::ErrorInvalidInput);
      for (int i = 0; i < 3; ++i) any_braking |= planner.diagnostics().robots[static_cast<std::size_t>(i)].braking;
      for (int s = 1; s <= 4; ++s) {
        const double w = s / 4.0;
        std::vector<JointVector> q;
        for (int i = 0; i < 3; ++i)
          q.push_back((1 - w) * previous[static_cast<std::size_t>(i)] + w * planner.position(i));
        for (int a = 0; a < 3; ++a)
          for (int b = a + 1; b < 3; ++b)
            EXPECT_GE(clearance(a, b, q[static_cast<std::size_t>(a)], q[static_cast<std::size_t>(b)]),
                      settings.guard_margin_m - 1e-9)
                << "task " << tasks << ", cycle " << k << ", pair " << a << b;
      }
      for (int i = 0; i < 3; ++i) previous[static_cast<std::size_t>(i)] = planner.position(i);
    }
    braked += any_braking;
  }
  std::printf("three robots: the guard braked in %d of %d tasks\n", braked, tasks);
  EXPECT_GE(braked, 5);  // not vacuous: the guard had to act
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
    EXPECT_EQ(g_allocations.load() - before, 0) << "task " << i;
    EXPECT_GE(best, settings.guard_margin_m - 1e-9) << "task " << i;
  }
}

TEST(Guard, InvalidSettingsAreRefused) {
  const std::vector<Task> tasks = sample_tasks(1, 1);
  PlannerSettings margin;
  margin.guard_margin_m = -0.01;
  EXPECT_THROW(Planner(task_robots(tasks[0]), margin), std::invalid_argument);
  PlannerSettings evaluations;
  evaluations.guard_max_evaluations = 0;
  EXPECT_THROW(Planner(task_robots(tasks[0]), evaluations), std::invalid_argument);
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
}

}  // namespace
