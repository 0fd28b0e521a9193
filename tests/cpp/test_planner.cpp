// Planner: no-conflict references, yielding along tau with the paper's length, priority rules, the
// both-modify prediction, the IK-failure path, N = 3, bad configurations, and an allocation-free step.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <string>
#include <vector>

#include "ssvplan/planner.hpp"

// Counting global operator new: the planner's step() must not allocate.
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
using ssvplan_test::deg;
using ssvplan_test::kRobotFile;

PlannerRobot robot(const std::string& name, const Eigen::Isometry3d& pose, const JointVector& start,
                   const JointVector& goal, int task_priority = 0) {
  PlannerRobot r{name, RobotModel::from_description_file(kRobotFile, pose), start, goal, {}, {}, task_priority};
  r.v_max = JointVector::Constant(6, 3.0);
  r.a_max = JointVector::Constant(6, 15.0);
  return r;
}

// A bent, non-singular arm reaching forward; two of them facing each other overlap at the forearms.
const JointVector kForward = deg({0, -30, 30, 0, 0, 0});
const JointVector kAside = deg({60, -30, 30, 0, 0, 0});

TEST(Planner, NoConflictReferencesAreTheGoals) {
  std::vector<PlannerRobot> robots{robot("A", base(0, 0, 0), kForward, kAside),
                                   robot("B", base(4.0, 0, 180), kForward, kAside)};
  Planner planner(std::move(robots), PlannerSettings{});
  for (int k = 0; k < 20; ++k) {
    const PlannerStatus status = planner.step();
    EXPECT_EQ(status, PlannerStatus::Ok);
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(planner.reference(i), planner.goal(i));
      EXPECT_FALSE(planner.diagnostics().robots[static_cast<std::size_t>(i)].modified);
    }
    EXPECT_FALSE(planner.diagnostics().pairs[0].conflict);
    EXPECT_GT(planner.diagnostics().pairs[0].clearance_m, 1.0);
  }
}

// Bases kApart apart facing each other, offset 0.1 m sideways: the forearms are a few centimetres apart
// head-on, inside the activation margin of near() (starts in contact are refused).
constexpr double kApart = 1.54;
std::vector<PlannerRobot> head_on(int priority_a, int priority_b) {
  return {robot("A", base(0, 0, 0), kForward, kAside, priority_a),
          robot("B", base(kApart, 0.1, 180), kForward, kAside, priority_b)};
}

/// The paper's settings with d_act = 0.1 m, so that head_on() starts in conflict.
constexpr double kActivation = 0.1;
PlannerSettings near() {
  PlannerSettings settings;
  settings.activation_margin_m = kActivation;
  return settings;
}

TEST(Planner, PairClearancesAreEveryCapsulePairOfTheSensedStateWhenEverRead) {
  // Three robots, two near and one far, guard on (the guard reads the matrix of near pairs only). After
  // each cycle, every robot pair's matrix is the brute force over the capsules the cycle sensed (data()),
  // bit for bit, and its minimum is the pair's clearance, also when it is first read after
  // update_kinematics() moved data() on.
  std::vector<PlannerRobot> robots{robot("A", base(0, 0, 0), kForward, kAside),
                                   robot("B", base(1.0, 0, 180), kAside, kForward),
                                   robot("C", base(0.5, 3.0, -90), kForward, kAside)};
  const PlannerSettings settings = PlannerSettings::preset("recommended");
  ASSERT_TRUE(settings.guard);
  Planner planner(std::move(robots), settings);
  for (int k = 0; k < 60; ++k) {
    planner.step();
    std::vector<RobotData> sensed;
    for (int i = 0; i < planner.robot_count(); ++i) sensed.push_back(planner.data(i));
    if (k % 2 == 1) planner.update_kinematics();
    for (int p = 0; p < planner.pair_count(); ++p) {
      const ssvplan::PairDiagnostics& pd = planner.diagnostics().pairs[static_cast<std::size_t>(p)];
      const RobotData& da = sensed[static_cast<std::size_t>(pd.robot_a)];
      const RobotData& db = sensed[static_cast<std::size_t>(pd.robot_b)];
      const double* matrix = planner.pair_clearances(p);
      double least = std::numeric_limits<double>::infinity();
      for (int x = 0; x < da.capsule_count(); ++x)
        for (int y = 0; y < db.capsule_count(); ++y) {
          const double c = ssvplan::capsule_clearance(da.capsules()[x], db.capsules()[y]).clearance;
          ASSERT_EQ(matrix[x * db.capsule_count() + y], c) << "cycle " << k << " pair " << p;
          least = std::min(least, c);
        }
      EXPECT_EQ(pd.clearance_m, least) << "cycle " << k << " pair " << p;
    }
  }
}

TEST(Planner, HeadOnConflictLowerPriorityYieldsAlongTau) {
  PlannerSettings settings = near();
  settings.predict_both_modify = false;
  Planner planner(head_on(1, 0), settings);
  planner.update_kinematics();
  const Eigen::Vector3d tcp_b = planner.data(1).tool_pose().translation();
  EXPECT_EQ(planner.step(), PlannerStatus::Avoiding);
  const auto& d = planner.diagnostics();
  const auto& pair = d.pairs[0];
  ASSERT_TRUE(pair.conflict);
  EXPECT_GT(pair.clearance_m, 0.0);
  EXPECT_LT(pair.clearance_m, kActivation);
  EXPECT_EQ(d.robots[0].rank, 0);
  EXPECT_EQ(d.robots[1].rank, 1);
  EXPECT_FALSE(d.robots[0].modified);
  EXPECT_TRUE(d.robots[1].yielded);
  EXPECT_EQ(planner.reference(0), planner.goal(0));
  // tau for B points from A's closest point to B's: -direction (direction is from b's point to a's).
  const Eigen::Vector3d tau_b = -pair.direction;
  EXPECT_GT(tau_b.y(), 0.5);  // B sits at +y: it is pushed further to +y
  const double l = 1.5 * std::abs(kActivation - pair.clearance_m);
  EXPECT_NEAR((d.robots[1].via_point - (tcp_b + l * tau_b)).norm(), 0.0, 1e-12);
  EXPECT_EQ(d.robots[1].ik_status, ssvplan::IkStatus::Converged);
  // The reference is the IK solution of the via point: its FK puts the TCP there, orientation held.
  ssvplan::RobotData check(planner.model(1));
  ASSERT_EQ(ssvplan::forward_kinematics(planner.model(1), check, planner.reference(1)), ssvplan::Result::Ok);
  EXPECT_NEAR((check.tool_pose().translation() - d.robots[1].via_point).norm(), 0.0, 1e-6);
}

TEST(Planner, PriorityWorkpieceFirstThenCloserToGoalThenFixedOrder) {
  PlannerSettings settings = near();
  settings.predict_both_modify = false;
  {  // B holds the workpiece: A yields.
    Planner planner(head_on(0, 1), settings);
    planner.step();
    EXPECT_TRUE(planner.diagnostics().robots[0].yielded);
    EXPECT_FALSE(planner.diagnostics().robots[1].yielded);
  }
  {  // Equal task priority: the robot closer to its goal keeps its path. A's goal is its start.
    std::vector<PlannerRobot> robots{robot("A", base(0, 0, 0), kForward, kForward),
                                     robot("B", base(kApart, 0.1, 180), kForward, kAside)};
    Planner planner(std::move(robots), settings);
    planner.step();
    EXPECT_LT(planner.diagnostics().robots[0].goal_distance_m, planner.diagnostics().robots[1].goal_distance_m);
    EXPECT_FALSE(planner.diagnostics().robots[0].yielded);
    EXPECT_TRUE(planner.diagnostics().robots[1].yielded);
  }
  {  // Fixed order B, A overrides the workpiece rule.
    settings.priority_rule = ssvplan::PriorityRule::Fixed;
    settings.fixed_order = {1, 0};
    Planner planner(head_on(1, 0), settings);
    planner.step();
    EXPECT_EQ(planner.diagnostics().robots[1].rank, 0);
    EXPECT_TRUE(planner.diagnostics().robots[0].yielded);
  }
}

TEST(Planner, BothModifyWhenThePredictionStillConflicts) {
  // B can barely move (v_max 1e-6 rad/s), so its yielding cannot open the gap, and A heads for a goal
  // that turns it towards B: the prediction shows the gap shrinking, so A modifies too, with -tau.
  std::vector<PlannerRobot> robots{robot("A", base(0, 0, 0), kForward, deg({-60, -30, 30, 0, 0, 0}), 1),
                                   robot("B", base(kApart, 0.1, 180), kForward, kAside, 0)};
  robots[1].v_max = JointVector::Constant(6, 1e-6);
  Planner planner(std::move(robots), near());
  planner.update_kinematics();
  const Eigen::Vector3d tcp_a = planner.data(0).tool_pose().translation();
  planner.step();
  const auto& d = planner.diagnostics();
  ASSERT_TRUE(d.pairs[0].conflict);
  EXPECT_TRUE(d.robots[1].yielded);
  EXPECT_TRUE(d.pairs[0].both_modify);
  EXPECT_LT(d.pairs[0].predicted_clearance_m, d.pairs[0].clearance_m);
  EXPECT_TRUE(d.robots[0].modified);
  EXPECT_FALSE(d.robots[0].yielded);
  const double l = 1.5 * std::abs(kActivation - d.pairs[0].clearance_m);
  EXPECT_NEAR((d.robots[0].via_point - (tcp_a + l * d.pairs[0].direction)).norm(), 0.0, 1e-12);
  EXPECT_NE(planner.reference(0), planner.goal(0));
}

TEST(Planner, HigherPriorityKeepsItsPathWhileTheYieldOpensTheGap) {
  // Both at rest in a static conflict: B's via point opens the gap, so A keeps its goal reference.
  Planner planner(head_on(1, 0), near());
  planner.step();
  const auto& d = planner.diagnostics();
  ASSERT_TRUE(d.pairs[0].conflict);
  EXPECT_TRUE(d.robots[1].yielded);
  EXPECT_FALSE(d.pairs[0].both_modify);
  EXPECT_GE(d.pairs[0].predicted_clearance_m, d.pairs[0].clearance_m);
  EXPECT_EQ(planner.reference(0), planner.goal(0));
}

TEST(Planner, LookaheadReactsBeforeContact) {
  // A turns towards B (far enough apart to start without conflict): with the brake-aware lookahead the
  // conflict is flagged while the clearance is still positive; without it, only at contact.
  const auto make = [](double lookahead) {
    std::vector<PlannerRobot> robots{
        robot("A", base(0, 0, 0), deg({60, -30, 30, 0, 0, 0}), deg({-60, -30, 30, 0, 0, 0}), 1),
        robot("B", base(1.4, 0.4, 180), kForward, kForward, 0)};
    PlannerSettings settings;
    settings.lookahead_s = lookahead;
    return Planner(std::move(robots), settings);
  };
  for (double lookahead : {0.0, 0.2}) {
    Planner planner = make(lookahead);
    ASSERT_GT(planner.step() == PlannerStatus::Ok ? planner.diagnostics().pairs[0].clearance_m : 0.0, 0.0);
    bool found = false;
    double clearance_at_first_conflict = 0.0;
    for (int k = 0; k < 500 && !found; ++k) {
      planner.step();
      found = planner.diagnostics().pairs[0].conflict;
      clearance_at_first_conflict = planner.diagnostics().pairs[0].clearance_m;
    }
    ASSERT_TRUE(found) << "lookahead " << lookahead;
    if (lookahead > 0.0) {
      EXPECT_GT(clearance_at_first_conflict, 0.01);
    } else {
      EXPECT_LT(clearance_at_first_conflict, 0.0);
    }
  }
}

TEST(Planner, IkFailureKeepsTheLastValidReferenceAndIsReported) {
  PlannerSettings settings = near();
  settings.predict_both_modify = false;
  settings.ik.mode = ssvplan::IkMode::PositionOnly;  // the numeric IK (the closed form would converge)
  settings.ik.max_iterations = 1;
  settings.ik.position_tolerance_m = 1e-15;  // unreachable in one iteration
  Planner planner(head_on(1, 0), settings);
  EXPECT_EQ(planner.step(), PlannerStatus::IkFailed);
  EXPECT_NE(planner.diagnostics().robots[1].ik_status, ssvplan::IkStatus::Converged);
  EXPECT_EQ(planner.reference(1), planner.goal(1));  // the last valid reference: the goal
}

TEST(Planner, ThreeRobotsPairwise) {
  std::vector<PlannerRobot> robots{robot("A", base(0, 0, 0), kForward, kAside, 2),
                                   robot("B", base(kApart, 0.1, 180), kForward, kAside, 1),
                                   robot("C", base(0.0, 5.0, 0), kForward, kAside, 0)};
  Planner planner(std::move(robots), near());
  EXPECT_EQ(planner.pair_count(), 3);
  planner.step();
  const auto& d = planner.diagnostics();
  EXPECT_EQ(d.pairs[0].robot_a, 0);
  EXPECT_EQ(d.pairs[0].robot_b, 1);
  EXPECT_TRUE(d.pairs[0].conflict);
  EXPECT_FALSE(d.pairs[1].conflict);  // A-C
  EXPECT_FALSE(d.pairs[2].conflict);  // B-C
  EXPECT_TRUE(d.robots[1].yielded);
  EXPECT_FALSE(d.robots[2].modified);
  EXPECT_EQ(d.robots[0].rank, 0);
  EXPECT_EQ(d.robots[1].rank, 1);
  EXPECT_EQ(d.robots[2].rank, 2);
}

TEST(Planner, SsvModeSeparatesTheHeadOnRobotsOverTime) {
  Planner planner(head_on(1, 0), near());
  double first = 0.0;
  for (int k = 0; k < 100; ++k) {
    planner.step();
    if (k == 0) first = planner.diagnostics().min_clearance_m;
    for (int i = 0; i < 2; ++i) {
      EXPECT_LE((planner.velocity(i).cwiseAbs() - planner.v_max(i)).maxCoeff(), 1e-12);
      EXPECT_LE((planner.acceleration(i).cwiseAbs() - planner.a_max(i)).maxCoeff(), 1e-9);
    }
  }
  EXPECT_GT(planner.diagnostics().min_clearance_m, first);
}

void expect_invalid(std::vector<PlannerRobot> robots, const PlannerSettings& settings, const std::string& message) {
  try {
    Planner planner(std::move(robots), settings);
    ADD_FAILURE() << "expected std::invalid_argument containing '" << message << "'";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find(message), std::string::npos) << error.what();
  }
}

TEST(Planner, InvalidConfigurationsAreRefusedWithClearMessages) {
  PlannerSettings negative_ts;
  negative_ts.cycle_time_s = -0.004;
  expect_invalid(head_on(1, 0), negative_ts, "cycle_time_s must be finite and > 0");
  PlannerSettings bad_margin;
  bad_margin.activation_margin_m = -0.1;
  expect_invalid(head_on(1, 0), bad_margin, "activation_margin_m");
  auto out_of_limits = head_on(1, 0);
  out_of_limits[1].goal[4] = 3.0;  // A5 limit is 120 deg
  expect_invalid(std::move(out_of_limits), PlannerSettings{}, "robot 1 'B': goal[4] = 3 is outside the joint limits");
  auto wrong_size = head_on(1, 0);
  wrong_size[0].start = JointVector::Zero(5);
  expect_invalid(std::move(wrong_size), PlannerSettings{}, "robot 0 'A': start: expected 6 joint values, got 5");
  PlannerSettings fixed;
  fixed.priority_rule = ssvplan::PriorityRule::Fixed;
  fixed.fixed_order = {0, 0};
  expect_invalid(head_on(1, 0), fixed, "fixed_order must be a permutation");
  PlannerSettings zone;
  zone.mode = PlannerMode::ZoneBlocking;
  zone.zone.min = Eigen::Vector3d(1, 1, 1);
  expect_invalid(head_on(1, 0), zone, "zone box");
  expect_invalid({}, PlannerSettings{}, "at least one robot");
  // Found by a blind test of the C++ API: each was accepted.
  auto fast = head_on(1, 0);
  fast[0].v_max[1] = 20.0;  // the KR6's A2 runs at most 300 deg/s (5.236 rad/s)
  expect_invalid(std::move(fast), PlannerSettings{},
                 "robot 0 'A': v_max[1] = 20 is above joint 'joint_a2''s own limit");
  PlannerSettings long_rollouts = PlannerSettings::preset("recommended");
  long_rollouts.coordination_horizon_s = 1e9;  // a simulated run never ended
  expect_invalid(head_on(1, 0), long_rollouts, "coordination_horizon_s must be at most 10 s");
  PlannerSettings unknown_mode;
  unknown_mode.mode = static_cast<PlannerMode>(9);
  expect_invalid(head_on(1, 0), unknown_mode, "planner: mode: unknown value 9");
  // Two goals 3 mm apart, closer than the guard lets robots rest (6 mm): they could never both arrive.
  const auto goal_clearance = [](double x) {
    const PlannerRobot a = robot("A", base(0, 0, 0), kAside, kForward);
    const PlannerRobot b = robot("B", base(x, 0.1, 180), kAside, kForward);
    ssvplan::RobotData da(a.model), db(b.model);
    ssvplan::forward_kinematics(a.model, da, a.goal);
    ssvplan::forward_kinematics(b.model, db, b.goal);
    double c = 0.0;
    ssvplan::min_clearance_value(da.capsules(), static_cast<std::size_t>(da.capsule_count()), db.capsules(),
                                 static_cast<std::size_t>(db.capsule_count()), c);
    return c;
  };
  double near_x = 0.5, far_x = kApart;  // in contact at 0.5 m, apart at kApart: bisect to 3 mm
  for (int k = 0; k < 60; ++k)
    (goal_clearance(0.5 * (near_x + far_x)) < 0.003 ? near_x : far_x) = 0.5 * (near_x + far_x);
  ASSERT_NEAR(goal_clearance(far_x), 0.003, 1e-6);
  std::vector<PlannerRobot> touching{robot("A", base(0, 0, 0), kAside, kForward),
                                     robot("B", base(far_x, 0.1, 180), kAside, kForward)};
  PlannerSettings guarded = PlannerSettings::preset("recommended");
  guarded.coordination = false;
  expect_invalid(touching, guarded, "rest at their goals");
  expect_invalid(touching, guarded, "the guard cannot let both rest there");
  Planner without_guard(touching, PlannerSettings{});  // contact only
}

TEST(Planner, StepAllocatesNothing) {
  for (PlannerMode mode : {PlannerMode::Ssv, PlannerMode::None, PlannerMode::StopAndWait, PlannerMode::ZoneBlocking}) {
    PlannerSettings settings;
    settings.mode = mode;
    settings.activation_margin_m = 0.05;
    settings.zone.min = Eigen::Vector3d(0.5, -0.5, 0.0);
    settings.zone.max = Eigen::Vector3d(0.9, 0.5, 1.0);
    Planner planner(head_on(1, 0), settings);
    const long before = g_allocations.load();
    for (int k = 0; k < 300; ++k) planner.step();
    EXPECT_EQ(g_allocations.load() - before, 0) << ssvplan::to_string(mode);
  }
}

}  // namespace

namespace {

TEST(Planner, DeadlockResolutionLetsAStalledRobotPass) {
  // A rests at its goal right in B's way; B (lower priority) stalls at the activation boundary. With
  // deadlock_swap_s B ranks first after 0.5 s of no progress, A yields, and both end at their goals.
  const auto run = [](double swap_s) {
    std::vector<PlannerRobot> robots{
        robot("A", base(0, 0, 0), kForward, kForward, 1),
        robot("B", base(1.4, 0.5, 180), deg({-60, -30, 30, 0, 0, 0}), deg({15, -30, 30, 0, 0, 0}), 0)};
    PlannerSettings settings;
    settings.activation_margin_m = 0.05;
    settings.lookahead_s = 0.2;
    settings.max_via_length_m = 0.05;
    settings.deadlock_swap_s = swap_s;
    Planner planner(std::move(robots), settings);
    bool boosted = false;
    PlannerStatus status = PlannerStatus::Ok;
    double closest = 1e9;
    for (int k = 0; k < 2500 && status != PlannerStatus::Finished; ++k) {
      status = planner.step();
      boosted |= planner.diagnostics().robots[1].boosted;
      closest = std::min(closest, planner.diagnostics().min_clearance_m);
    }
    return std::make_tuple(status, boosted, closest);
  };
  const auto [status_off, boosted_off, closest_off] = run(0.0);
  EXPECT_NE(status_off, PlannerStatus::Finished);  // the paper's rule alone: B waits forever
  EXPECT_FALSE(boosted_off);
  const auto [status_on, boosted_on, closest_on] = run(0.5);
  EXPECT_EQ(status_on, PlannerStatus::Finished);
  EXPECT_TRUE(boosted_on);
  EXPECT_GT(closest_on, 0.0);
  (void)closest_off;
}

}  // namespace

namespace {

TEST(Planner, SlideMovesTheViaPointAcrossTauTowardsTheGoal) {
  PlannerSettings settings = near();
  settings.predict_both_modify = false;
  settings.slide_length_m = 0.03;
  Planner planner(head_on(1, 0), settings);
  planner.update_kinematics();
  const Eigen::Vector3d tcp_b = planner.data(1).tool_pose().translation();
  ssvplan::RobotData goal_b(planner.model(1));
  ssvplan::forward_kinematics(planner.model(1), goal_b, planner.goal(1));
  planner.step();
  const auto& d = planner.diagnostics();
  const Eigen::Vector3d tau_b = -d.pairs[0].direction;
  const Eigen::Vector3d shift = d.robots[1].via_point - tcp_b;
  // Along tau: the paper's l; across it: slide_length_m towards the goal, nothing away from it.
  EXPECT_NEAR(shift.dot(tau_b), 1.5 * std::abs(kActivation - d.pairs[0].clearance_m), 1e-12);
  const Eigen::Vector3d across = shift - shift.dot(tau_b) * tau_b;
  const Eigen::Vector3d to_goal = goal_b.tool_pose().translation() - tcp_b;
  const Eigen::Vector3d goal_across = to_goal - to_goal.dot(tau_b) * tau_b;
  EXPECT_NEAR(across.norm(), std::min(0.03, goal_across.norm()), 1e-12);  // capped where the goal is nearer
  EXPECT_GT(across.norm(), 0.01);
  EXPECT_NEAR(across.normalized().dot(goal_across.normalized()), 1.0, 1e-12);
}

TEST(Planner, ViaTurnTurnsTheViaPointsToolTowardsTheGoalOrientation) {
  // B yields; its goal orientation differs from the current one by 60 degrees about z (joint 1), or by
  // 0.02 rad about the tool axis (joint 6). The via point keeps the current orientation with
  // via_turn_rad = 0 (the paper), and turns it towards the goal's by min(via_turn_rad, what is left).
  const auto angle = [](const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
    return Eigen::AngleAxisd(a.transpose() * b).angle();
  };
  struct Case {
    double turn;
    JointVector goal;
  };
  JointVector wrist_goal = kForward;
  wrist_goal[5] += 0.02;
  for (const Case& c : {Case{0.0, kAside}, Case{0.05, kAside}, Case{0.05, wrist_goal}}) {
    PlannerSettings settings = near();
    settings.predict_both_modify = false;
    settings.via_turn_rad = c.turn;
    std::vector<PlannerRobot> robots{robot("A", base(0, 0, 0), kForward, kAside, 1),
                                     robot("B", base(kApart, 0.1, 180), kForward, c.goal, 0)};
    Planner planner(std::move(robots), settings);
    planner.update_kinematics();
    const Eigen::Matrix3d now = planner.data(1).tool_pose().linear();
    ssvplan::RobotData at(planner.model(1));
    ssvplan::forward_kinematics(planner.model(1), at, c.goal);
    const Eigen::Matrix3d goal = at.tool_pose().linear();
    planner.step();
    ASSERT_TRUE(planner.diagnostics().robots[1].yielded);
    ASSERT_EQ(planner.diagnostics().robots[1].ik_status, ssvplan::IkStatus::Converged);
    ssvplan::forward_kinematics(planner.model(1), at, planner.reference(1));
    const Eigen::Matrix3d via = at.tool_pose().linear();
    const double turned = std::min(c.turn, angle(now, goal));
    EXPECT_NEAR(angle(now, via), turned, 1e-6) << c.turn;
    EXPECT_NEAR(angle(via, goal), angle(now, goal) - turned, 1e-6) << c.turn;  // towards the goal
    EXPECT_NEAR((at.tool_pose().translation() - planner.diagnostics().robots[1].via_point).norm(), 0.0, 1e-6);
  }
  PlannerSettings bad = near();
  bad.via_turn_rad = -0.1;
  EXPECT_THROW(Planner(head_on(1, 0), bad), std::invalid_argument);
}

TEST(Planner, GoalBlockingRuleLetsTheRobotWhoseGoalIsInTheWayGoLast) {
  // A rests at its goal (its start) in B's path; B's goal is clear of A. The paper's rule ranks A first
  // (it is at its goal), the blocking rule ranks B first, and the ranking holds at every cycle.
  const auto robots = [] {
    return std::vector<PlannerRobot>{
        robot("A", base(0, 0, 0), kForward, kForward),
        robot("B", base(1.4, 0.5, 180), deg({-60, -30, 30, 0, 0, 0}), deg({15, -30, 30, 0, 0, 0}))};
  };
  PlannerSettings settings;
  settings.activation_margin_m = 0.05;
  {
    Planner paper(robots(), settings);
    paper.step();
    EXPECT_EQ(paper.diagnostics().robots[0].rank, 0);
    EXPECT_EQ(paper.diagnostics().robots[0].goal_blocking_m, 0.0);  // not computed by this rule
  }
  settings.priority_rule = ssvplan::PriorityRule::TaskThenGoalBlockingThenGoalDistance;
  Planner planner(robots(), settings);
  planner.step();
  const auto& d = planner.diagnostics();
  EXPECT_GT(d.robots[0].goal_blocking_m, settings.activation_margin_m);  // B's path meets A
  EXPECT_LT(d.robots[1].goal_blocking_m, d.robots[0].goal_blocking_m);
  EXPECT_EQ(d.robots[1].rank, 0);
  // The workpiece rule still comes first.
  auto holding = robots();
  holding[0].task_priority = 1;
  Planner workpiece(std::move(holding), settings);
  workpiece.step();
  EXPECT_EQ(workpiece.diagnostics().robots[0].rank, 0);
  // set_goal re-measures: with B's goal back at its start, B's path is empty and A blocks nothing.
  ASSERT_EQ(planner.set_goal(1, deg({-60, -30, 30, 0, 0, 0})), PlannerStatus::Ok);
  planner.step();
  EXPECT_LT(planner.diagnostics().robots[0].goal_blocking_m, settings.activation_margin_m);
}

TEST(Planner, RankingWithGoalBlocking) {
  using ssvplan::PriorityInput;
  using ssvplan::PriorityRule;
  const PriorityRule rule = PriorityRule::TaskThenGoalBlockingThenGoalDistance;
  const PriorityInput near_blocking{0, 0.1, 0, false, 0.2, ssvplan::kMaxRobots};
  const PriorityInput far_clear{0, 0.8, 0, false, 0.0, ssvplan::kMaxRobots};
  EXPECT_TRUE(ssvplan::ranks_higher(rule, far_clear, 1, near_blocking, 0));
  EXPECT_TRUE(ssvplan::ranks_higher(PriorityRule::TaskThenGoalDistance, near_blocking, 0, far_clear, 1));
  const PriorityInput holding{1, 0.9, 0, false, 0.5, ssvplan::kMaxRobots};
  EXPECT_TRUE(ssvplan::ranks_higher(rule, holding, 1, far_clear, 0));
  PriorityInput boosted = near_blocking;
  boosted.boosted = true;
  EXPECT_TRUE(ssvplan::ranks_higher(rule, boosted, 1, holding, 0));
  // A coordination order ranks below a deadlock boost and above every criterion of the rules.
  PriorityInput ordered = near_blocking;
  ordered.order_rank = 0;
  PriorityInput second = holding;
  second.order_rank = 1;
  for (const PriorityRule r : {rule, PriorityRule::TaskThenGoalDistance, PriorityRule::Fixed}) {
    EXPECT_TRUE(ssvplan::ranks_higher(r, ordered, 1, holding, 0));
    EXPECT_TRUE(ssvplan::ranks_higher(r, ordered, 1, second, 0));
    EXPECT_TRUE(ssvplan::ranks_higher(r, second, 1, far_clear, 0));
    EXPECT_TRUE(ssvplan::ranks_higher(r, boosted, 1, ordered, 0));
  }
}

}  // namespace

namespace {

TEST(Planner, WithATrackingToleranceEveryStateWithinItOfTheStartKeepsTheMargin) {
  // A start 6.5 mm from a wall keeps the guard's 5 mm margin itself, but a real robot 5 mrad off it on
  // each joint came 1.7 mm into a table (blind test): with a tolerance, setup checks the start's whole
  // tolerance box, and a first measurement within the tolerance leaves the command at the start.
  const PlannerRobot a = robot("A", base(0, 0, 0), kAside, kAside);
  ssvplan::RobotData d(a.model);
  ssvplan::forward_kinematics(a.model, d, a.start);
  double x_max = -1e9;
  for (int k = 0; k < d.capsule_count(); ++k)
    x_max = std::max(
        {x_max, d.capsules()[k].p0.x() + d.capsules()[k].radius, d.capsules()[k].p1.x() + d.capsules()[k].radius});
  const std::vector<ssvplan::NamedObstacle> wall{
      {"wall", ssvplan::Obstacle::plane(Eigen::Vector3d(x_max + 0.0065, 0, 0), Eigen::Vector3d(-1, 0, 0))}};
  PlannerSettings settings = PlannerSettings::preset("recommended");
  settings.coordination = false;
  Planner exact({a}, settings, wall);  // tolerance 0: the start alone is checked
  settings.tracking_tolerance_rad = 0.005;
  try {
    Planner refused({a}, settings, wall);
    ADD_FAILURE() << "a start whose tolerance box reaches into the margin was accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("robot 0 'A': start: within tracking_tolerance_rad of the start"),
              std::string::npos)
        << error.what();
    EXPECT_NE(std::string(error.what()).find("obstacle 'wall'"), std::string::npos) << error.what();
  }
  // Away from the wall: a first measurement within the tolerance keeps the command at the start, one
  // outside it is synchronised to.
  settings.tracking_tolerance_rad = 0.005;
  for (const double offset : {0.004, 0.02}) {
    Planner planner({a}, settings);
    ssvplan::CycleInput input;
    ssvplan::CycleOutput output;
    input.robots[0].position = a.start + JointVector::Constant(6, offset);
    planner.update(input, output);
    if (offset < settings.tracking_tolerance_rad)
      EXPECT_LT((planner.position(0) - a.start).cwiseAbs().maxCoeff(), 1e-12) << "moved off the start";
    else  // synchronised, then one cycle towards the goal (the start): 15 rad/s^2 (4 ms)^2 / 2 = 0.12 mrad
      EXPECT_LT((planner.position(0) - input.robots[0].position).cwiseAbs().maxCoeff(), 2e-4) << "not synchronised";
    EXPECT_FALSE(ssvplan::is_error(planner.robot_status(0))) << ssvplan::to_string(planner.robot_status(0));
  }
}

}  // namespace
