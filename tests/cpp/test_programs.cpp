// Robot programs and interference zones: the zone table (one holder per zone, grants in request order,
// atomic grants), the motion check against dense sampling of the simulated motion, the interlock in
// randomized cells (a robot never has a capsule in a zone it does not hold, checked every cycle), and the
// program runner (dwell timing, the workpiece raising the task priority, cycles, no allocation).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "ssvplan/cell.hpp"
#include "ssvplan/interference_zones.hpp"
#include "ssvplan/planner.hpp"

#include "allocation_counter.hpp"
#include "cell_test_support.hpp"

using ssvplan_test::g_allocations;

namespace {

using ssvplan::Cell;
using ssvplan::CellRobotState;
using ssvplan::CellSettings;
using ssvplan::InterferenceZone;
using ssvplan::JointVector;
using ssvplan::Obstacle;
using ssvplan::Planner;
using ssvplan::PlannerMode;
using ssvplan::PlannerRobot;
using ssvplan::PlannerSettings;
using ssvplan::ProgramTarget;
using ssvplan::RobotData;
using ssvplan::RobotModel;
using ssvplan::RobotProgram;
using ssvplan::ZoneTable;

using ssvplan_test::base;
using ssvplan_test::deg;
using ssvplan_test::kRobotFile;

// A random joint vector in a sane working range of a KR6 (in front of it, above the floor).
JointVector random_pose(std::mt19937& rng) {
  std::uniform_real_distribution<double> a1(-70, 70), a2(-100, -50), a3(70, 120), a4(-40, 40), a5(30, 90), a6(-90, 90);
  return deg({a1(rng), a2(rng), a3(rng), a4(rng), a5(rng), a6(rng)});
}

TEST(ZoneTable, GrantsInRequestOrderAndAtomically) {
  ZoneTable table(3);
  EXPECT_TRUE(table.request(0, 0b011, 0, 1));
  EXPECT_EQ(table.grant(), 0b1u);
  EXPECT_EQ(table.holder(0), 0);
  EXPECT_EQ(table.holder(1), 0);
  // Robot 1 wants zone 1 (held), robot 2 (later) wants zones 1 and 2, robot 3 (latest) only zone 2: zone 2
  // is free but an earlier waiter wants it, so robot 3 must wait too (request order per zone).
  table.request(1, 0b010, 0, 2);
  table.request(2, 0b110, 5, 3);
  table.request(3, 0b100, 9, 4);
  EXPECT_EQ(table.grant(), 0u);
  EXPECT_EQ(table.holder(2), -1);  // atomic: robot 2 got nothing while zone 1 is taken
  table.release(0, 1);
  EXPECT_EQ(table.grant(), 0b10u);  // robot 1 first: it asked first
  EXPECT_EQ(table.holder(1), 1);
  table.release(1, 1);
  EXPECT_EQ(table.grant(), 0b100u);
  table.release(2, 1);
  table.release(2, 2);
  EXPECT_EQ(table.grant(), 0b1000u);
  EXPECT_EQ(table.holder(2), 3);
}

TEST(ZoneTable, AHolderIsNotQueuedBehindAWaiterThatNeedsItsZone) {
  // Robot 1 rests inside zone 1 (its target, or its home) and holds it. Robot 0 asks first for zones 0 and 1;
  // robot 1 then asks for zone 0. Robot 0 cannot be granted before robot 1 has moved on and released zone
  // 1, so zone 0 goes to robot 1 (before: both waited for ever).
  ZoneTable table(3);
  table.request(1, 0b010, 0, 0);
  EXPECT_EQ(table.grant(), 0b10u);
  table.request(0, 0b011, 0, 1);
  table.request(1, 0b001, 0, 2);
  EXPECT_EQ(table.grant(), 0b10u);
  EXPECT_EQ(table.holder(0), 1);
  // Through a chain: robot 2 (between them) asks for zone 2, which robot 0 wants too. Robot 2 waits for
  // robot 0, which waits for robot 1: robot 1 is not held behind either.
  ZoneTable chain(3);
  chain.request(1, 0b010, 0, 0);
  EXPECT_EQ(chain.grant(), 0b10u);
  chain.request(0, 0b111, 0, 1);
  chain.request(2, 0b100, 0, 2);
  chain.request(1, 0b101, 0, 3);
  EXPECT_EQ(chain.grant(), 0b10u);
  EXPECT_EQ(chain.holder(2), 1);
  // Robot 0 is still first among the others: once robot 1 releases everything, robot 0 (not 2) is granted.
  for (int z = 0; z < 3; ++z) chain.release(1, z);
  EXPECT_EQ(chain.grant(), 0b1u);
  // A robot that holds nothing an earlier waiter needs keeps its place behind it.
  ZoneTable fair(2);
  fair.request(1, 0b10, 0, 0);
  EXPECT_EQ(fair.grant(), 0b10u);
  fair.request(0, 0b11, 0, 1);
  fair.request(2, 0b01, 0, 2);
  EXPECT_EQ(fair.grant(), 0u);
}

TEST(ZoneTable, TiesOfOneCycleByPriorityThenIndex) {
  ZoneTable table(1);
  table.request(0, 1, 0, 7);
  table.request(2, 1, 1, 7);
  table.request(1, 1, 1, 7);
  EXPECT_EQ(table.grant(), 0b10u);  // priority 1, lower index
  table.release(1, 0);
  EXPECT_EQ(table.grant(), 0b100u);
  table.release(2, 0);
  EXPECT_EQ(table.grant(), 0b1u);
}

TEST(ZoneTable, RandomizedNeverTwoHoldersAndFifoPerZone) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    ZoneTable table(4);
    std::vector<std::int64_t> asked(8, -1);
    std::vector<std::uint32_t> mask(8, 0);
    for (std::int64_t step = 0; step < 60; ++step) {
      const int robot = static_cast<int>(rng() % 8);
      if (rng() % 2 && !table.pending(robot) && table.held(robot) == 0) {
        mask[static_cast<std::size_t>(robot)] = 1u + static_cast<std::uint32_t>(rng() % 15);
        asked[static_cast<std::size_t>(robot)] = step;
        table.request(robot, mask[static_cast<std::size_t>(robot)], static_cast<int>(rng() % 3), step);
      } else {
        for (int z = 0; z < 4; ++z) table.release(robot, z);
      }
      const std::uint32_t granted = table.grant();
      for (int r = 0; r < 8; ++r) {
        if (!(granted >> r & 1u)) continue;
        EXPECT_EQ(table.held(r) & mask[static_cast<std::size_t>(r)], mask[static_cast<std::size_t>(r)]);
        // No earlier waiter wanted any of the zones just granted.
        for (int o = 0; o < 8; ++o)
          if (o != r && table.pending(o) && asked[static_cast<std::size_t>(o)] < asked[static_cast<std::size_t>(r)]) {
            EXPECT_EQ(mask[static_cast<std::size_t>(o)] & mask[static_cast<std::size_t>(r)], 0u);
          }
      }
      for (int z = 0; z < 4; ++z) {
        int holders = 0;
        for (int r = 0; r < 8; ++r) holders += (table.held(r) >> z) & 1u;
        EXPECT_LE(holders, 1);
      }
    }
  }
}

// The motion check is sound: a motion it calls clear never brings a capsule into the zone at any cycle of
// the simulated motion (nor halfway between cycles), with and without time synchronization.
TEST(MotionCheck, SoundAgainstTheSimulatedMotion) {
  for (const bool synchronized : {false, true}) {
    std::mt19937 rng(synchronized ? 5 : 6);
    RobotModel model = RobotModel::from_description_file(kRobotFile, base(0.0, 0.0));
    model.set_tool_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.1), 0.04);
    RobotData scratch(model), data(model);
    int clear = 0, touching = 0;
    for (int trial = 0; trial < 60; ++trial) {
      const JointVector from = random_pose(rng), to = random_pose(rng);
      std::uniform_real_distribution<double> u(-0.2, 0.7), h(0.05, 0.3);
      const Obstacle zone =
          Obstacle::box(Eigen::Vector3d(u(rng), u(rng) - 0.25, 0.2 + u(rng)), Eigen::Vector3d(h(rng), h(rng), h(rng)));
      ssvplan::MotionCheckOptions options;
      options.synchronized = synchronized;
      const bool touches = ssvplan::motion_touches_zone(model, scratch, from, to, zone, options).touches;
      PlannerSettings s = PlannerSettings::preset("paper");
      s.mode = PlannerMode::None;
      s.synchronized = synchronized;
      Planner planner(
          {PlannerRobot{"A", model, from, to, JointVector::Constant(6, 3.0), JointVector::Constant(6, 15.0), 0}}, s);
      bool inside = false;
      JointVector previous = from;
      for (int k = 0; k < 2000 && !inside; ++k) {
        const ssvplan::PlannerStatus st = planner.step();
        for (const double f : {0.5, 1.0}) {
          const JointVector q = previous + f * (planner.position(0) - previous);
          ssvplan::forward_kinematics(model, data, q);
          inside |= ssvplan::robot_in_zone(data, zone, 0.0);
        }
        previous = planner.position(0);
        if (st == ssvplan::PlannerStatus::Finished) break;
      }
      if (!touches) {
        EXPECT_FALSE(inside) << "trial " << trial << " synchronized " << synchronized;
      }
      (touches ? touching : clear) += 1;
      touching += inside;
    }
    EXPECT_GT(clear, 10);  // both outcomes are exercised
    EXPECT_GT(touching, 10);
  }
}

// Two KR6 facing each other 900 mm apart, one zone between them.
Planner facing_planner(PlannerMode mode, std::vector<JointVector> start) {
  RobotModel a = RobotModel::from_description_file(kRobotFile, base(0.0, 0.0));
  RobotModel b = RobotModel::from_description_file(kRobotFile, base(0.9, 180.0));
  a.set_tool_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.08), 0.035);
  b.set_tool_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.08), 0.035);
  PlannerSettings s = PlannerSettings::preset(mode == PlannerMode::Ssv ? "recommended" : "paper");
  s.mode = mode;
  const JointVector v = JointVector::Constant(6, 3.0), acc = JointVector::Constant(6, 15.0);
  return Planner(
      {PlannerRobot{"A", a, start[0], start[0], v, acc, 0}, PlannerRobot{"B", b, start[1], start[1], v, acc, 0}}, s);
}

RobotProgram random_program(std::mt19937& rng, int cycles) {
  RobotProgram p;
  std::uniform_real_distribution<double> dwell(0.0, 0.2);
  const int count = 2 + static_cast<int>(rng() % 3);
  for (int k = 0; k < count; ++k) {
    ProgramTarget t;
    t.joints = random_pose(rng);
    t.dwell_s = dwell(rng);
    t.speed = 0.5 + 0.5 * static_cast<double>(rng() % 2);
    p.targets.push_back(t);
  }
  p.cycles = cycles;
  return p;
}

TEST(Interlock, NoCapsuleInAZoneItDoesNotHold) {
  std::mt19937 rng(3);
  int waited = 0;
  for (int trial = 0; trial < 8; ++trial) {
    std::vector<JointVector> start = {deg({90, -90, 100, 0, 60, 0}), deg({90, -90, 100, 0, 60, 0})};
    Planner planner = facing_planner(PlannerMode::None, start);
    const std::vector<InterferenceZone> zones = {
        {"middle", Obstacle::box(Eigen::Vector3d(0.45, 0.0, 0.5), Eigen::Vector3d(0.3, 1.4, 1.0))}};
    std::vector<RobotProgram> programs = {random_program(rng, 2), random_program(rng, 2)};
    for (int i = 0; i < 2; ++i) {  // home last, outside the zone (a robot resting inside keeps its zone)
      ProgramTarget home;
      home.joints = start[static_cast<std::size_t>(i)];
      programs[static_cast<std::size_t>(i)].targets.push_back(home);
    }
    Cell cell(std::move(planner), programs, zones, CellSettings{true});
    ASSERT_EQ(cell.target_count(0), static_cast<int>(programs[0].targets.size()));
    EXPECT_EQ(cell.target_count(2), 0);
    EXPECT_EQ(cell.motion_zones(0, cell.target_count(0), false), 0u);  // out of range: no bits, no read past
    std::vector<RobotData> data;
    for (int i = 0; i < 2; ++i) data.emplace_back(cell.planner().model(i));
    long allocations = 0;
    for (int k = 0; k < 6000 && !cell.finished(); ++k) {
      const long before = g_allocations.load();
      cell.step();
      allocations += g_allocations.load() - before;
      for (int i = 0; i < 2; ++i) {
        ssvplan::forward_kinematics(cell.planner().model(i), data[static_cast<std::size_t>(i)],
                                    cell.planner().position(i));
        if (ssvplan::robot_in_zone(data[static_cast<std::size_t>(i)], zones[0].box, 0.0)) {
          ASSERT_EQ(cell.zone_holder(0), i) << "trial " << trial << " cycle " << k;
        }
      }
      waited += cell.state(0) == CellRobotState::WaitingForZone || cell.state(1) == CellRobotState::WaitingForZone;
    }
    EXPECT_TRUE(cell.finished()) << "trial " << trial;
    EXPECT_EQ(allocations, 0);  // requests, grants, releases and their motion checks allocate nothing
  }
  EXPECT_GT(waited, 0);  // the interlock was exercised
}

TEST(Program, DwellAttachPriorityCyclesNoAllocation) {
  std::vector<JointVector> start = {deg({0, -90, 100, 0, 60, 0}), deg({60, -90, 100, 0, 60, 0})};
  Planner planner = facing_planner(PlannerMode::Ssv, start);
  RobotProgram a;
  ProgramTarget pick;
  pick.joints = deg({30, -80, 100, 0, 70, 0});
  pick.dwell_s = 0.4;
  pick.attach = true;
  pick.workpiece = ssvplan::Capsule{Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.15), 0.04};
  ProgramTarget place;
  place.joints = deg({-30, -80, 100, 0, 70, 0});
  place.dwell_s = 0.2;
  place.detach = true;
  place.speed = 0.5;
  a.targets = {pick, place};
  a.cycles = 3;
  Cell cell(std::move(planner), {a});
  const double dt = cell.planner().settings().cycle_time_s;
  double arrived_at = -1.0, left_at = -1.0;
  bool saw_raised = false;
  CellRobotState previous = cell.state(0);
  const long before = g_allocations.load();
  for (int k = 0; k < 5000 && !cell.finished(); ++k) {
    cell.step();
    const CellRobotState now = cell.state(0);
    if (cell.target_index(0) == 0 && previous == CellRobotState::Moving && now == CellRobotState::Dwelling &&
        arrived_at < 0)
      arrived_at = cell.time_s();
    if (arrived_at >= 0 && left_at < 0 && cell.target_index(0) == 1) left_at = cell.time_s();
    if (cell.target_index(0) == 1 && cell.state(0) == CellRobotState::Moving) {
      saw_raised |= cell.planner().task_priority(0) == 1;
      EXPECT_EQ(cell.planner().model(0).capsule_local(cell.planner().model(0).link_capsule_count()).p1.z(), 0.15);
    }
    if (cell.target_index(0) == 0 && cell.cycles_completed(0) > 0 && now == CellRobotState::Moving) {
      EXPECT_EQ(cell.planner().task_priority(0), 0);  // detached: back to its priority
    }
    previous = now;
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_TRUE(cell.program_completed(0));
  EXPECT_EQ(cell.cycles_completed(0), 3);
  ASSERT_EQ(cell.cycle_end_times_s(0).size(), 3u);
  EXPECT_LT(cell.cycle_end_times_s(0)[0], cell.cycle_end_times_s(0)[1]);
  EXPECT_TRUE(saw_raised);
  EXPECT_NEAR(left_at - arrived_at, 0.4, 2.5 * dt);
  EXPECT_EQ(cell.state(1), CellRobotState::NoProgram);
}

// The workpiece's raise of the task priority saturates: a robot already at INT_MAX keeps it (base + 1
// overflowed, undefined behaviour that the sanitizer build reports), and goes back to it on detach.
TEST(Program, AttachAtTheLargestPriorityKeepsIt) {
  constexpr int kTop = std::numeric_limits<int>::max();
  std::vector<JointVector> start = {deg({0, -90, 100, 0, 60, 0}), deg({60, -90, 100, 0, 60, 0})};
  Planner planner = facing_planner(PlannerMode::Ssv, start);
  planner.set_task_priority(0, kTop);
  RobotProgram a;
  ProgramTarget pick;
  pick.joints = deg({30, -80, 100, 0, 70, 0});
  pick.attach = true;
  pick.workpiece = ssvplan::Capsule{Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.15), 0.04};
  ProgramTarget place;
  place.joints = deg({-30, -80, 100, 0, 70, 0});
  place.detach = true;
  a.targets = {pick, place};
  Cell cell(std::move(planner), {a});
  bool held = false;
  for (int k = 0; k < 5000 && !cell.finished(); ++k) {
    cell.step();
    EXPECT_EQ(cell.planner().task_priority(0), kTop) << "cycle " << k;
    held |= cell.target_index(0) == 1;
  }
  EXPECT_TRUE(held);
  EXPECT_TRUE(cell.program_completed(0));
}

// Two KR6 facing each other, placed so that one joint vector brings both tools to the same point between
// them: the programs' first targets overlap, as a place on a shared fixture and the other robot's approach
// right above it do in the cell suite.
Planner overlapping_planner(double target_clearance_m, const JointVector& middle, const JointVector& home) {
  RobotModel a = RobotModel::from_description_file(kRobotFile, base(0.0, 0.0));
  a.set_tool_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.08), 0.035);
  RobotData data(a);
  ssvplan::forward_kinematics(a, data, middle);
  RobotModel b = RobotModel::from_description_file(kRobotFile, base(2.0 * data.tool_pose().translation().x(), 180.0));
  b.set_tool_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.08), 0.035);
  PlannerSettings s = PlannerSettings::preset("recommended");
  s.program_target_clearance_m = target_clearance_m;
  const JointVector v = JointVector::Constant(6, 3.0), acc = JointVector::Constant(6, 15.0);
  return Planner({PlannerRobot{"A", a, home, home, v, acc, 0}, PlannerRobot{"B", b, home, home, v, acc, 0}}, s);
}

// The smallest clearance between the moving capsules of the two robots at joints qa and qb.
double moving_clearance(const Planner& planner, std::vector<RobotData>& data, const JointVector& qa,
                        const JointVector& qb) {
  ssvplan::forward_kinematics(planner.model(0), data[0], qa);
  ssvplan::forward_kinematics(planner.model(1), data[1], qb);
  double low = std::numeric_limits<double>::infinity();
  for (int x = 0; x < data[0].capsule_count(); ++x)
    for (int y = 0; y < data[1].capsule_count(); ++y)
      if (planner.model(0).capsule_frame(x) >= 0 && planner.model(1).capsule_frame(y) >= 0)
        low = std::min(low, ssvplan::capsule_clearance(data[0].capsules()[x], data[1].capsules()[y]).clearance);
  return low;
}

// A program of two targets: `there` (with a 0.1 s dwell), then `back`.
RobotProgram there_and_back(const JointVector& there_joints, const JointVector& back_joints) {
  RobotProgram program;
  ProgramTarget there, back;
  there.joints = there_joints;
  there.dwell_s = 0.1;
  back.joints = back_joints;
  program.targets = {there, back};
  return program;
}

TEST(TargetClearance, OverlappingTargetsTakeTurns) {
  const JointVector middle = deg({0, -60, 110, 0, 40, 0});
  const JointVector home = deg({90, -90, 100, 0, 60, 0});
  RobotProgram program = there_and_back(middle, home);
  program.cycles = 2;
  const int max_cycles = 4000;  // 16 s; one program cycle alone takes about 1.5 s
  {
    Cell cell(overlapping_planner(0.05, middle, home), {program, program});
    std::vector<RobotData> data;
    for (int i = 0; i < 2; ++i) data.emplace_back(cell.planner().model(i));
    ASSERT_LT(moving_clearance(cell.planner(), data, middle, middle), 0.0);  // the targets overlap
    int waited = 0;
    long allocations = 0;
    double low = std::numeric_limits<double>::infinity();
    int k = 0;
    for (; k < max_cycles && !cell.finished(); ++k) {
      const long before = g_allocations.load();
      cell.step();
      allocations += g_allocations.load() - before;
      waited += cell.state(1) == CellRobotState::WaitingForTarget || cell.state(0) == CellRobotState::WaitingForTarget;
      // Never both on their way to (or at) targets closer than the clearance.
      if (cell.state(0) != CellRobotState::WaitingForTarget && cell.state(1) != CellRobotState::WaitingForTarget &&
          cell.state(0) != CellRobotState::Done && cell.state(1) != CellRobotState::Done) {
        EXPECT_GE(moving_clearance(cell.planner(), data, cell.planner().goal(0), cell.planner().goal(1)), 0.05)
            << "cycle " << k;
      }
      low = std::min(low, cell.planner().diagnostics().min_clearance_m);
    }
    EXPECT_TRUE(cell.finished()) << "after " << k << " cycles";
    EXPECT_EQ(cell.cycles_completed(0), 2);
    EXPECT_EQ(cell.cycles_completed(1), 2);
    EXPECT_GT(waited, 0);
    EXPECT_GT(cell.waiting_s(1), 0.0);
    EXPECT_EQ(cell.zone_waiting_s(1), 0.0);
    EXPECT_GE(low, cell.planner().settings().guard_margin_m - 1e-9);
    EXPECT_EQ(allocations, 0);
  }
  {
    // Without it both head for the middle at once (ssv and the guard then sort it out): the invariant
    // above is the rule's doing.
    Cell cell(overlapping_planner(0.0, middle, home), {program, program});
    std::vector<RobotData> data;
    for (int i = 0; i < 2; ++i) data.emplace_back(cell.planner().model(i));
    double low_goals = std::numeric_limits<double>::infinity();
    for (int k = 0; k < max_cycles && !cell.finished(); ++k) {
      cell.step();
      EXPECT_NE(cell.state(0), CellRobotState::WaitingForTarget);
      low_goals =
          std::min(low_goals, moving_clearance(cell.planner(), data, cell.planner().goal(0), cell.planner().goal(1)));
      EXPECT_GE(cell.planner().diagnostics().min_clearance_m, cell.planner().settings().guard_margin_m - 1e-9);
    }
    EXPECT_LT(low_goals, 0.0);
  }
}

// Two KR6 facing each other 1 m apart, tools down at 0.45 m: `out` (tool at y = +0.25 m for A, -0.25 m for
// B), `across` (tool 0.14 m short of where the other robot's tool is at `out`: its wrist overlaps the other
// robot resting at `out`, while the two `across` poses keep 61 mm) and `near` (0.19 m short: 20 mm clear of
// the other at `out`). The same joint vectors serve both robots, as they face each other.
struct AcrossCell {
  JointVector out = deg({-26.5651, -53.2677, 78.2542, 0.0, 65.0135, 153.4349});
  JointVector across = deg({12.4074, -61.3898, 90.4229, 0.0, 60.9669, 192.4074});
  JointVector near = deg({6.8428, -62.7856, 92.4325, 0.0, 60.3532, 186.8428});

  Planner planner() const {
    RobotModel a = RobotModel::from_description_file(kRobotFile, base(0.0, 0.0));
    RobotModel b = RobotModel::from_description_file(kRobotFile, base(1.0, 180.0));
    for (RobotModel* m : {&a, &b}) m->set_tool_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.10), 0.04);
    const PlannerSettings s = PlannerSettings::preset("recommended");  // program_target_clearance_m 0.05
    const JointVector v = JointVector::Constant(6, 3.0), acc = JointVector::Constant(6, 15.0);
    return Planner({PlannerRobot{"A", a, out, out, v, acc, 0}, PlannerRobot{"B", b, out, out, v, acc, 0}}, s);
  }

  RobotProgram there_and_back(const JointVector& there_joints) const { return ::there_and_back(there_joints, out); }
};

// With tools (the cell's target clearance counts them; moving_clearance() above counts link capsules).
double clearance_with_tools(const Planner& planner, const JointVector& qa, const JointVector& qb) {
  RobotData a(planner.model(0)), b(planner.model(1));
  ssvplan::forward_kinematics(planner.model(0), a, qa);
  ssvplan::forward_kinematics(planner.model(1), b, qb);
  double low = std::numeric_limits<double>::infinity();
  for (int x = 0; x < a.capsule_count(); ++x)
    for (int y = 0; y < b.capsule_count(); ++y)
      low = std::min(low, ssvplan::capsule_clearance(a.capsules()[x], b.capsules()[y]).clearance);
  return low;
}

TEST(TargetClearance, WaitsThatCannotEndAreBroken) {
  const AcrossCell setup;
  const Planner reference = setup.planner();
  const double needed = reference.settings().program_target_clearance_m;
  const auto run_to_end = [](Cell& cell, int max_cycles) {
    long allocations = 0;
    double low = std::numeric_limits<double>::infinity();
    for (int k = 0; k < max_cycles && !cell.finished(); ++k) {
      const long before = g_allocations.load();
      cell.step();
      allocations += g_allocations.load() - before;
      low = std::min(low, cell.planner().diagnostics().min_clearance_m);
    }
    EXPECT_EQ(allocations, 0);
    EXPECT_GE(low, cell.planner().settings().guard_margin_m - 1e-9);
  };
  {
    // Each robot's first target overlaps the other's resting place, and the two targets keep the
    // clearance: each would wait for the other to leave, for ever. The one whose target keeps more
    // clearance (equal here: the first) starts; the other follows once the first one's goal has moved.
    ASSERT_LT(clearance_with_tools(reference, setup.across, setup.out), 0.0);
    ASSERT_GT(clearance_with_tools(reference, setup.across, setup.across), needed);
    Cell cell(setup.planner(), {setup.there_and_back(setup.across), setup.there_and_back(setup.across)});
    EXPECT_EQ(cell.state(0), CellRobotState::Moving);
    EXPECT_EQ(cell.state(1), CellRobotState::WaitingForTarget);
    cell.step();
    EXPECT_EQ(cell.state(1), CellRobotState::Moving);
    run_to_end(cell, 3000);
    EXPECT_TRUE(cell.program_completed(0));
    EXPECT_TRUE(cell.program_completed(1));
  }
  {
    // B's target comes within the clearance of A, which has no program and stays where it is: B goes.
    const double clearance = clearance_with_tools(reference, setup.out, setup.near);
    ASSERT_GT(clearance, reference.settings().guard_margin_m);
    ASSERT_LT(clearance, needed);
    Cell cell(setup.planner(), {RobotProgram{}, setup.there_and_back(setup.near)});
    EXPECT_EQ(cell.state(0), CellRobotState::NoProgram);
    EXPECT_EQ(cell.state(1), CellRobotState::Moving);
    run_to_end(cell, 3000);
    EXPECT_TRUE(cell.program_completed(1));
  }
  {
    // A's program ends at `near`, where B's target `near` is too close to it: B waits while A is on its
    // way, and goes once A is done there.
    RobotProgram a_program;
    ProgramTarget stay;
    stay.joints = setup.near;
    a_program.targets = {stay};
    ASSERT_LT(clearance_with_tools(reference, setup.near, setup.near), needed);
    Cell cell(setup.planner(), {a_program, setup.there_and_back(setup.near)});
    EXPECT_EQ(cell.state(1), CellRobotState::WaitingForTarget);
    bool waited_while_a_moved = false;
    for (int k = 0; k < 3000 && cell.state(0) != CellRobotState::Done; ++k) {
      waited_while_a_moved |= cell.state(1) == CellRobotState::WaitingForTarget;
      cell.step();
    }
    EXPECT_TRUE(waited_while_a_moved);
    EXPECT_EQ(cell.state(0), CellRobotState::Done);
    cell.step();
    EXPECT_EQ(cell.state(1), CellRobotState::Moving);
    run_to_end(cell, 3000);
    EXPECT_TRUE(cell.program_completed(0));
  }
}

TEST(Cell, ASimulatedRunIsTheSameHoweverFastTheCallerSteps) {
  // Cell::step() is the planner's simulated cycle: the coordination layer's results (priority orders on
  // every new target, with a fixed latency) fall on the same cycle whether the caller steps flat out or
  // slowly, as for a Planner alone. (Stepping through update() with ideal measurements applied a result
  // whenever the worker happened to be done.)
  const AcrossCell setup;
  Cell fast(setup.planner(), {setup.there_and_back(setup.across), setup.there_and_back(setup.across)});
  Cell slow(setup.planner(), {setup.there_and_back(setup.across), setup.there_and_back(setup.across)});
  ASSERT_TRUE(fast.planner().settings().coordination && fast.planner().settings().coordination_on_goal);
  int k = 0;
  for (; k < 3000 && !fast.finished(); ++k) {
    const ssvplan::PlannerStatus a = fast.step();
    std::this_thread::sleep_for(std::chrono::microseconds(300));
    const ssvplan::PlannerStatus b = slow.step();
    ASSERT_EQ(a, b) << "cycle " << k;
    for (int i = 0; i < 2; ++i) {
      ASSERT_TRUE(fast.planner().position(i) == slow.planner().position(i)) << "cycle " << k << " robot " << i;
      ASSERT_EQ(fast.state(i), slow.state(i)) << "cycle " << k << " robot " << i;
    }
    const ssvplan::CoordinationStats& x = fast.planner().coordination_stats();
    const ssvplan::CoordinationStats& y = slow.planner().coordination_stats();
    ASSERT_TRUE(x.requests == y.requests && x.applied == y.applied && x.unchanged == y.unchanged)
        << "cycle " << k << ": requests " << x.requests << " / " << y.requests;
  }
  EXPECT_TRUE(fast.finished() && slow.finished());
  EXPECT_GE(fast.planner().coordination_stats().goal_requests, 2);
}

TEST(Program, SetupErrorsNameRobotEntryAndField) {
  std::vector<JointVector> start = {deg({90, -90, 100, 0, 60, 0}), deg({90, -90, 100, 0, 60, 0})};
  const auto message = [&](RobotProgram p, std::vector<InterferenceZone> zones = {}) {
    try {
      Cell cell(facing_planner(PlannerMode::None, start), {RobotProgram{}, p}, zones);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  ProgramTarget t;
  t.joints = deg({0, -80, 100, 0, 70, 0});
  t.dwell_s = -1.0;
  EXPECT_NE(message(RobotProgram{{t}, 1}).find("robot 1 'B' program[0].dwell_s"), std::string::npos);
  t.dwell_s = 0.0;
  t.speed = 1.5;
  EXPECT_NE(message(RobotProgram{{t, t}, 1}).find("program[0].speed"), std::string::npos);
  t.speed = 1.0;
  EXPECT_NE(message(RobotProgram{{t}, 0}).find("cycles"), std::string::npos);
  EXPECT_NE(
      message(RobotProgram{{t}, 1}, {{"z", Obstacle::box(Eigen::Vector3d::Zero(), Eigen::Vector3d(0.1, 0.0, 0.1))}})
          .find("zone 0 'z'.size_m"),
      std::string::npos);
  // Beyond kMaxCoordinate: the field is named, not the rotation.
  EXPECT_NE(message(RobotProgram{{t}, 1},
                    {{"z", Obstacle::box(Eigen::Vector3d(0x1p101, 0.0, 0.0), Eigen::Vector3d(0.1, 0.1, 0.1))}})
                .find("zone 0 'z'.center_m: a coordinate beyond 2^101 m"),
            std::string::npos);
  EXPECT_NE(
      message(RobotProgram{{t}, 1}, {{"z", Obstacle::box(Eigen::Vector3d::Zero(), Eigen::Vector3d(0x1p103, 0.1, 0.1))}})
          .find("zone 0 'z'.size_m: half an edge beyond 2^101 m"),
      std::string::npos);
}

// With the guard, a robot comes to rest no closer to an obstacle than guard_margin_m + guard_escape_m, so a
// program target closer than that would be waited for for ever: it is refused at setup, naming robot,
// entry, capsule and obstacle; without the guard only contact is refused.
TEST(Program, ATargetTheGuardCannotReachIsRefused) {
  const std::vector<JointVector> start = {deg({90, -90, 100, 0, 60, 0}), deg({90, -90, 100, 0, 60, 0})};
  ProgramTarget t;
  t.joints = deg({0, -80, 100, 0, 70, 0});
  // A sphere `gap` below the end of B's tool capsule at the target (B's model with its tool, as the cell has).
  RobotModel b = RobotModel::from_description_file(kRobotFile, base(0.9, 180.0));
  b.set_tool_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.08), 0.035);
  RobotData data(b);
  ssvplan::forward_kinematics(b, data, t.joints);
  const ssvplan::Capsule tool = data.capsules()[b.link_capsule_count()];
  const Eigen::Vector3d low = tool.p0.z() < tool.p1.z() ? tool.p0 : tool.p1;
  // program: B runs a program with the one target; otherwise the target is B's goal (the planner alone).
  const auto message = [&](PlannerMode mode, bool guard, double gap, bool program = true) {
    RobotModel a = RobotModel::from_description_file(kRobotFile, base(0.0, 0.0));
    a.set_tool_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.08), 0.035);
    PlannerSettings s = PlannerSettings::preset("recommended");
    s.mode = mode;
    s.guard = guard;
    const double r = 0.02;
    const Obstacle sphere = Obstacle::sphere(low - Eigen::Vector3d(0, 0, tool.radius + gap + r), r);
    const JointVector v = JointVector::Constant(6, 3.0), acc = JointVector::Constant(6, 15.0);
    try {
      Planner planner({PlannerRobot{"A", a, start[0], start[0], v, acc, 0},
                       PlannerRobot{"B", b, start[1], program ? start[1] : t.joints, v, acc, 0}},
                      s, {{"post", sphere}});
      if (program) Cell cell(std::move(planner), {RobotProgram{}, RobotProgram{{t}, 1}});
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const PlannerSettings preset = PlannerSettings::preset("recommended");
  const double rest = preset.guard_margin_m + preset.guard_escape_m;
  ASSERT_GT(rest, 0.002);
  const std::string refused = message(PlannerMode::Ssv, true, rest - 0.001);
  EXPECT_NE(refused.find("robot 1 'B' program[0].joints: capsule"), std::string::npos) << refused;
  EXPECT_NE(refused.find("from obstacle 'post', closer than guard_margin_m + guard_escape_m"), std::string::npos)
      << refused;
  EXPECT_EQ(message(PlannerMode::Ssv, true, rest + 0.001), "no error");
  EXPECT_EQ(message(PlannerMode::None, false, rest - 0.001), "no error");
  EXPECT_NE(message(PlannerMode::None, false, -0.001).find("is in contact with obstacle 'post'"), std::string::npos);
  // The same holds for a goal.
  const std::string goal = message(PlannerMode::Ssv, true, rest - 0.001, false);
  EXPECT_NE(goal.find("robot 1 'B': goal:"), std::string::npos) << goal;
  EXPECT_NE(goal.find("(guard_margin_m + guard_escape_m with the guard, 0 without)"), std::string::npos) << goal;
  EXPECT_EQ(message(PlannerMode::Ssv, true, rest + 0.001, false), "no error");
}

// A capsule only the first joint moves (the KR6's L1, 25 mm off the A1 axis) depends on q[0] alone, and q[0]
// passes every value between two targets: where that capsule comes closer to an obstacle than the guard
// lets a robot rest, the guard would hold the robot before it for ever, even though both ends keep the
// margin. Refused at setup with the guard; a leg that stays clear of the dip, and any leg without the
// guard, are accepted.
TEST(Program, AWayTheFirstJointCannotTurnThroughIsRefused) {
  RobotModel probe = RobotModel::from_description_file(kRobotFile, base(0.0, 0.0));
  const int l1 = 1;
  ASSERT_EQ(probe.capsule_name(l1), "L1");
  ASSERT_FALSE(probe.capsule_fixed(l1));
  RobotData data(probe);
  const auto with_first = [](double q1) { return deg({q1, -90, 100, 0, 60, 0}); };
  ssvplan::forward_kinematics(probe, data, with_first(0.0));
  // A sphere 3 mm from L1 straight out along +x at 250 mm height, where q1 = 0 turns L1's offset.
  const ssvplan::Capsule column = data.capsules()[l1];
  const double r = 0.02;
  Eigen::Vector3d centre(0.0, 0.0, 0.25);
  centre.x() =
      column.p0.x() + (column.p1.x() - column.p0.x()) * (0.25 - column.p0.z()) / (column.p1.z() - column.p0.z());
  centre.x() += column.radius + r;
  for (int pass = 0; pass < 6; ++pass)  // the closest point of the tilted segment is not quite level with it
    centre.x() += 0.003 - ssvplan::capsule_obstacle_clearance(column, Obstacle::sphere(centre, r)).clearance;
  const Obstacle sphere = Obstacle::sphere(centre, r);
  const auto l1_clearance = [&](double q1) {
    ssvplan::forward_kinematics(probe, data, with_first(q1));
    return ssvplan::capsule_obstacle_clearance(data.capsules()[l1], sphere).clearance;
  };
  ASSERT_NEAR(l1_clearance(0.0), 0.003, 1e-6);
  ASSERT_GT(l1_clearance(-90.0), 0.007);  // both ends keep the guard's rest margin (6 mm) ...
  ASSERT_GT(l1_clearance(90.0), 0.007);
  ASSERT_GT(l1_clearance(-60.0), 0.007);
  // program: A runs a program with the one target; otherwise the target is A's goal (the planner alone).
  const auto message = [&](bool guard, double from_deg, double to_deg, bool program = true) {
    RobotModel a = RobotModel::from_description_file(kRobotFile, base(0.0, 0.0));
    RobotModel b = RobotModel::from_description_file(kRobotFile, base(0.9, 180.0));
    PlannerSettings s = PlannerSettings::preset("recommended");
    s.mode = guard ? PlannerMode::Ssv : PlannerMode::None;
    s.guard = guard;
    const JointVector v = JointVector::Constant(6, 3.0), acc = JointVector::Constant(6, 15.0);
    const JointVector rest_b = deg({0, -90, 100, 0, 60, 0});
    ProgramTarget t;
    t.joints = with_first(to_deg);
    try {
      const JointVector goal = program ? with_first(from_deg) : t.joints;
      Planner planner({PlannerRobot{"A", a, with_first(from_deg), goal, v, acc, 0},
                       PlannerRobot{"B", b, rest_b, rest_b, v, acc, 0}},
                      s, {{"post", sphere}});
      if (program) Cell cell(std::move(planner), {RobotProgram{{t}, 1}, RobotProgram{}});
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string refused = message(true, -90.0, 90.0);  // ... but q1 = 0 lies between them
  EXPECT_NE(refused.find("robot 0 'A' program[0].joints: on the way from the start, capsule 'L1' (moved by the "
                         "first joint alone) passes"),
            std::string::npos)
      << refused;
  EXPECT_NE(refused.find("from obstacle 'post'"), std::string::npos) << refused;
  EXPECT_EQ(message(true, -90.0, -60.0), "no error");
  EXPECT_EQ(message(false, -90.0, 90.0), "no error");
  // The same holds for a planner's way from its start to its goal.
  const std::string goal = message(true, -90.0, 90.0, false);
  EXPECT_NE(goal.find("robot 0 'A': goal: on the way from the start, capsule 'L1'"), std::string::npos) << goal;
  EXPECT_EQ(message(true, -90.0, -60.0, false), "no error");
}

}  // namespace
