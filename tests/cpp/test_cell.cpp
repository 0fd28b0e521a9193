// A real cell: capsule-obstacle clearances against an independent reference (dense sampling plus golden
// section in long double on the signed distance function), the controller's cycle with measured states
// (noise within the tolerance, latency, a frozen drive, a robot disabled mid-motion, NaN), live changes,
// and no allocation in any of them. The safety checks are on the simulated *actual* positions.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "ssvplan/obstacle.hpp"
#include "ssvplan/planner.hpp"

#include "allocation_counter.hpp"
#include "cell_test_support.hpp"

using ssvplan_test::g_allocations;

namespace {

using ssvplan::Capsule;
using ssvplan::CycleInput;
using ssvplan::CycleOutput;
using ssvplan::JointVector;
using ssvplan::NamedObstacle;
using ssvplan::Obstacle;
using ssvplan::Planner;
using ssvplan::PlannerMode;
using ssvplan::PlannerRobot;
using ssvplan::PlannerSettings;
using ssvplan::PlannerStatus;
using ssvplan::RobotData;
using ssvplan::RobotModel;
using ssvplan::RobotStatus;

using Real = long double;
using V3 = Eigen::Matrix<Real, 3, 1>;

// ---- the reference: signed distance of a point to each shape, in long double, written from the
// definitions (not from obstacle.hpp), minimised along the capsule axis by sampling then golden section
// (the signed distance of a convex set is convex along a line).
Real point_sdf(const Obstacle& o, const V3& x) {
  switch (o.type) {
    case ssvplan::ObstacleType::Plane: return o.normal.cast<Real>().dot(x - o.center.cast<Real>());
    case ssvplan::ObstacleType::Sphere: return (x - o.center.cast<Real>()).norm() - o.radius;
    case ssvplan::ObstacleType::Capsule: {
      const V3 a = o.center.cast<Real>();
      const V3 d = o.p1.cast<Real>() - a;
      const Real t = std::clamp((x - a).dot(d) / std::max(d.squaredNorm(), Real(1e-300)), Real(0), Real(1));
      return (x - (a + t * d)).norm() - o.radius;
    }
    case ssvplan::ObstacleType::Box: {
      const V3 local = o.rotation.cast<Real>().transpose() * (x - o.center.cast<Real>());
      Real outside = 0, inside = -1e300L;
      for (int i = 0; i < 3; ++i) {
        const Real q = std::abs(local[i]) - Real(o.half_size[i]);
        outside += q > 0 ? q * q : 0;
        inside = std::max(inside, q);
      }
      return outside > 0 ? std::sqrt(outside) : inside;
    }
  }
  return 0;
}

Real reference_clearance(const Capsule& c, const Obstacle& o) {
  const V3 p0 = c.p0.cast<Real>();
  const V3 d = c.p1.cast<Real>() - p0;
  const auto f = [&](Real s) { return point_sdf(o, p0 + s * d); };
  constexpr int kSamples = 2000;
  int best = 0;
  Real best_value = f(0);
  for (int k = 1; k <= kSamples; ++k) {
    const Real v = f(Real(k) / kSamples);
    if (v < best_value) best_value = v, best = k;
  }
  Real lo = std::max(0, best - 1) / Real(kSamples), hi = std::min(kSamples, best + 1) / Real(kSamples);
  const Real g = (std::sqrt(Real(5)) - 1) / 2;
  for (int it = 0; it < 200; ++it) {
    const Real a = hi - g * (hi - lo), b = lo + g * (hi - lo);
    if (f(a) < f(b))
      hi = b;
    else
      lo = a;
  }
  return std::min({best_value, f((lo + hi) / 2), f(0), f(1)}) - Real(c.radius);
}

Eigen::Matrix3d random_rotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized().toRotationMatrix();
}

TEST(Obstacle, ClearancesMatchTheReferenceOnRandomShapes) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0), size(0.0, 0.6), radius(0.0, 0.2);
  int inside = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    Obstacle o;
    switch (trial % 4) {
      case 0:
        o = Obstacle::plane(Eigen::Vector3d(u(rng), u(rng), u(rng)), Eigen::Vector3d(u(rng), u(rng), u(rng) + 1.5));
        break;
      case 1: o = Obstacle::sphere(Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.5, radius(rng)); break;
      case 2:
        o = Obstacle::capsule(Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.5,
                              Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.5, radius(rng));
        break;
      default:
        // Degenerate boxes too: zero edges (a face, a segment, a point).
        o = Obstacle::box(Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.3,
                          Eigen::Vector3d(size(rng), trial % 16 == 3 ? 0.0 : size(rng), size(rng)),
                          random_rotation(rng));
    }
    ASSERT_TRUE(ssvplan::is_valid(o));
    Capsule c{Eigen::Vector3d(u(rng), u(rng), u(rng)), Eigen::Vector3d(u(rng), u(rng), u(rng)), radius(rng)};
    if (trial % 7 == 0) c.p1 = c.p0;                                     // a sphere
    if (trial % 11 == 0) c.p1 = c.p0 + 1e-9 * Eigen::Vector3d::UnitX();  // nearly one
    const ssvplan::ClearanceResult r = ssvplan::capsule_obstacle_clearance(c, o);
    const double expected = static_cast<double>(reference_clearance(c, o));
    ASSERT_NEAR(r.clearance, expected, 1e-9) << "trial " << trial << " type " << ssvplan::to_string(o.type);
    // The reported point attains it, and moving it along direction increases the obstacle's distance.
    EXPECT_NEAR(static_cast<double>(point_sdf(o, r.point_a.cast<Real>())) - c.radius, r.clearance, 1e-9);
    EXPECT_NEAR(r.direction.norm(), 1.0, 1e-12);
    EXPECT_GT(static_cast<double>(point_sdf(o, (r.point_a + 1e-4 * r.direction).cast<Real>()) -
                                  point_sdf(o, r.point_a.cast<Real>())),
              0.5e-4);
    inside += r.clearance < 0.0;
  }
  EXPECT_GT(inside, 500);  // overlaps are exercised, not only separated pairs
}

// ---- a cell: two KR6 facing each other over a table, a fence, the floor.
using ssvplan_test::base;
using ssvplan_test::deg;
using ssvplan_test::kRobotFile;

std::vector<NamedObstacle> cell_obstacles() {
  return {{"floor", Obstacle::plane(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ())},
          {"table", Obstacle::box(Eigen::Vector3d(0.45, -0.15, 0.125), Eigen::Vector3d(0.30, 0.80, 0.25))},
          {"rail", Obstacle::capsule(Eigen::Vector3d(0.30, -0.15, 0.36), Eigen::Vector3d(0.47, -0.27, 0.36), 0.03)},
          {"fence", Obstacle::box(Eigen::Vector3d(0.45, -0.67, 0.8), Eigen::Vector3d(2.0, 0.04, 1.6))}};
}

// The paper's tasks (tool down, 450 mm from each base axis): A P -> PA holding a workpiece, B PB -> P.
std::vector<PlannerRobot> cell_robots() {
  RobotModel a = RobotModel::from_description_file(kRobotFile, base(0.0, 0.0));
  a.set_tool_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.1), 0.04);
  RobotModel b = RobotModel::from_description_file(kRobotFile, base(0.9, 180.0));
  const JointVector v = JointVector::Constant(6, 3.0), acc = JointVector::Constant(6, 15.0);
  return {
      PlannerRobot{"A", a, deg({0, -75.26, 100.61, 0, 64.65, 0}), deg({90, -75.26, 100.61, 0, 64.65, 0}), v, acc, 1},
      PlannerRobot{"B", b, deg({-45, -75.31, 100.67, 0, 64.64, 0}), deg({0, -75.26, 100.61, 0, 64.65, 0}), v, acc, 0}};
}

PlannerSettings recommended(double tolerance = 0.0, int latency = 0) {
  PlannerSettings s = PlannerSettings::preset("recommended");
  s.tracking_tolerance_rad = tolerance;
  s.latency_cycles = latency;
  return s;
}

/// Smallest clearance between the robots and to the obstacles, with the robots at q (actual positions).
struct Clearances {
  double robots{0.0};
  double obstacles{0.0};
};

Clearances measure(const Planner& planner, const std::vector<NamedObstacle>& obstacles,
                   const std::vector<JointVector>& q) {
  std::vector<RobotData> data;
  for (int i = 0; i < planner.robot_count(); ++i) {
    data.emplace_back(planner.model(i));
    ssvplan::forward_kinematics(planner.model(i), data.back(), q[static_cast<std::size_t>(i)]);
  }
  Clearances out{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  for (int i = 0; i < planner.robot_count(); ++i) {
    for (int j = i + 1; j < planner.robot_count(); ++j) {
      ssvplan::ClearanceResult r;
      ssvplan::min_clearance(data[i].capsules(), data[i].capsule_count(), data[j].capsules(), data[j].capsule_count(),
                             r);
      out.robots = std::min(out.robots, r.clearance);
    }
    for (const NamedObstacle& o : obstacles)
      for (int k = 0; k < data[i].capsule_count(); ++k)
        if (planner.model(i).capsule_frame(k) >= 0)
          out.obstacles =
              std::min(out.obstacles, ssvplan::capsule_obstacle_clearance(data[i].capsules()[k], o.shape).clearance);
  }
  return out;
}

TEST(Cell, NoneHitsTheRailSsvWithTheGuardKeepsTheMarginToEverything) {
  const auto obstacles = cell_obstacles();
  {
    PlannerSettings none;
    none.mode = PlannerMode::None;
    Planner planner(cell_robots(), none, obstacles);
    double worst = 1.0;
    for (int k = 0; k < 400 && planner.step() != PlannerStatus::Finished; ++k)
      worst = std::min(worst, measure(planner, obstacles, {planner.position(0), planner.position(1)}).obstacles);
    EXPECT_LT(worst, 0.0);
  }
  Planner planner(cell_robots(), recommended(), obstacles);
  PlannerStatus status = PlannerStatus::Ok;
  Clearances worst{1.0, 1.0};
  for (int k = 0; k < 2000 && status != PlannerStatus::Finished; ++k) {
    status = planner.step();
    const Clearances c = measure(planner, obstacles, {planner.position(0), planner.position(1)});
    worst.robots = std::min(worst.robots, c.robots);
    worst.obstacles = std::min(worst.obstacles, c.obstacles);
  }
  EXPECT_EQ(status, PlannerStatus::Finished);
  EXPECT_GE(worst.robots, 0.005 - 1e-9);
  EXPECT_GE(worst.obstacles, 0.005 - 1e-9);
}

// The obstacle rule lets go at 1.5 times its activation, and in between a robot heads straight for its
// goal's position; that state (ObstacleContact::engaged) is the planner's own and reset() must clear it
// like the rest: a run after a reset at any cycle, the band's included, repeats the first bit for bit.
TEST(Cell, AResetAnywhereRepeatsTheFirstRunIncludingTheObstacleRulesRelease) {
  const auto obstacles = cell_obstacles();
  Planner planner(cell_robots(), recommended(), obstacles);
  std::vector<std::array<JointVector, 2>> first;
  std::vector<bool> modified;
  for (int k = 0; k < 400; ++k) {
    planner.step();
    first.push_back({planner.position(0), planner.position(1)});
    modified.push_back(planner.diagnostics().robots[0].modified && !planner.diagnostics().robots[0].obstacle_conflict &&
                       !planner.diagnostics().robots[0].yielded);
  }
  int band_cycles = 0;
  for (const bool m : modified) band_cycles += m ? 1 : 0;
  EXPECT_GT(band_cycles, 0);  // A leaves the rail between its activation and the release
  for (const int at : {40, 80, 120, 160, 200}) {
    planner.reset();
    for (int k = 0; k < at; ++k) planner.step();
    planner.reset();
    for (int k = 0; k < 400; ++k) {
      planner.step();
      ASSERT_EQ(planner.position(0), first[static_cast<std::size_t>(k)][0]) << "reset at " << at << ", cycle " << k;
      ASSERT_EQ(planner.position(1), first[static_cast<std::size_t>(k)][1]) << "reset at " << at << ", cycle " << k;
    }
  }
}

// Mode none with the guard: A drives at the rail, B at A, and the guard holds both back, cycle after cycle.
// Every cycle's proofs of their steps fail, as they must (their rest states are closer than the margin):
// a proof that failed last cycle checks the rest state first and ends there, instead of running the
// whole budget (the three failing proofs of the pair took up to 39 evaluations a cycle that way; now 3).
TEST(Cell, TheGuardHoldingRobotsBackEndsEachFailingProofEarly) {
  const auto obstacles = cell_obstacles();
  PlannerSettings s;
  s.mode = PlannerMode::None;
  s.guard = true;
  s.guard_margin_m = 0.005;
  Planner planner(cell_robots(), s, obstacles);
  int held = 0;
  int most = 0;
  Clearances worst{1.0, 1.0};
  for (int k = 0; k < 400 && planner.step() != PlannerStatus::Finished; ++k) {
    const Clearances c = measure(planner, obstacles, {planner.position(0), planner.position(1)});
    worst.robots = std::min(worst.robots, c.robots);
    worst.obstacles = std::min(worst.obstacles, c.obstacles);
    if (!planner.diagnostics().robots[0].braking) continue;
    ++held;
    most = std::max(most, planner.diagnostics().guard_evaluations);
  }
  EXPECT_GE(worst.robots, s.guard_margin_m - 1e-9);
  EXPECT_GE(worst.obstacles, s.guard_margin_m - 1e-9);
  ASSERT_GE(held, 300);  // A stays held at the rail
  EXPECT_LE(most, 2 * s.guard_max_evaluations);
}

TEST(Cell, StartsAndGoalsInContactAreRefusedNamingRobotCapsuleAndObstacle) {
  auto robots = cell_robots();
  std::vector<NamedObstacle> obstacles = cell_obstacles();
  obstacles.push_back({"post", Obstacle::sphere(Eigen::Vector3d(0.45, 0.0, 0.45), 0.03)});  // at A's tool start
  try {
    Planner planner(std::move(robots), recommended(), obstacles);
    ADD_FAILURE() << "expected a refusal";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("robot 0 'A': start"), std::string::npos) << what;
    EXPECT_NE(what.find("'post'"), std::string::npos) << what;
    EXPECT_NE(what.find("capsule '"), std::string::npos) << what;
  }
  std::vector<NamedObstacle> bad = {{"wall", Obstacle::plane(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero())}};
  EXPECT_THROW(Planner(cell_robots(), recommended(), bad), std::invalid_argument);
}

/// The simulated plant: each robot's actual position follows the command latency cycles late, plus
/// noise within the tolerance, unless its drive is frozen.
struct Plant {
  std::vector<std::vector<JointVector>> sent;  // per robot, the commands so far
  std::vector<JointVector> actual;
  std::vector<bool> frozen;
  int latency{0};
  double noise{0.0};
  std::mt19937 rng{5};

  explicit Plant(const Planner& p, int latency_cycles, double noise_rad) : latency(latency_cycles), noise(noise_rad) {
    for (int i = 0; i < p.robot_count(); ++i) {
      sent.push_back({p.position(i)});
      actual.push_back(p.position(i));
      frozen.push_back(false);
    }
  }
  void advance(const CycleOutput& out) {
    std::uniform_real_distribution<double> u(-noise, noise);
    for (std::size_t i = 0; i < actual.size(); ++i) {
      sent[i].push_back(out.robots[i].position);
      if (frozen[i]) continue;
      const std::size_t index =
          sent[i].size() - 1 >= static_cast<std::size_t>(latency) ? sent[i].size() - 1 - latency : 0;
      actual[i] = sent[i][index];
      for (int j = 0; j < actual[i].size(); ++j) actual[i][j] += u(rng);
    }
  }
  void measured(CycleInput& in) const {
    for (std::size_t i = 0; i < actual.size(); ++i) in.robots[i].position = actual[i];
  }
};

struct FaultRun {
  Clearances worst{1.0, 1.0};
  std::vector<RobotStatus> last_status;
  PlannerStatus last{PlannerStatus::Ok};
  long allocations{0};
};

/// Runs the cell through update() with the plant; `event(k, planner, plant, input)` injects faults.
template <class Event>
FaultRun run_with_plant(double tolerance, int latency, double noise, int cycles, Event event) {
  const auto obstacles = cell_obstacles();
  Planner planner(cell_robots(), recommended(tolerance, latency), obstacles);
  Plant plant(planner, latency, noise);
  CycleInput input;
  CycleOutput output;
  FaultRun run;
  for (int k = 0; k < cycles; ++k) {
    plant.measured(input);
    event(k, planner, plant, input);
    const long before = g_allocations.load();
    run.last = planner.update(input, output);
    run.allocations += g_allocations.load() - before;
    plant.advance(output);
    const Clearances c = measure(planner, obstacles, plant.actual);
    run.worst.robots = std::min(run.worst.robots, c.robots);
    run.worst.obstacles = std::min(run.worst.obstacles, c.obstacles);
  }
  for (int i = 0; i < planner.robot_count(); ++i) run.last_status.push_back(planner.robot_status(i));
  return run;
}

TEST(Cell, NoiseWithinTheToleranceAndLatencyKeepTheMarginOnTheActualPositions) {
  for (int latency : {0, 1, 3}) {
    const FaultRun run = run_with_plant(0.002, latency, 0.0019, 700, [](int, Planner&, Plant&, CycleInput&) {});
    EXPECT_GE(run.worst.robots, 0.005 - 1e-9) << "latency " << latency;
    EXPECT_GE(run.worst.obstacles, 0.005 - 1e-9) << "latency " << latency;
    EXPECT_EQ(run.last, PlannerStatus::Finished) << "latency " << latency;
    EXPECT_EQ(run.allocations, 0);
  }
}

TEST(Cell, AFrozenDriveIsATrackingErrorAndTheOthersKeepTheirMargin) {
  const FaultRun run = run_with_plant(0.002, 1, 0.0, 700, [](int k, Planner&, Plant& plant, CycleInput&) {
    if (k == 60) plant.frozen[1] = true;  // B's drives stop mid-motion
  });
  EXPECT_EQ(run.last_status[1], RobotStatus::TrackingError);
  EXPECT_TRUE(ssvplan::is_error(run.last_status[1]));
  EXPECT_EQ(run.last, PlannerStatus::Fault);
  EXPECT_GE(run.worst.robots, 0.005 - 1e-9);
  EXPECT_GE(run.worst.obstacles, 0.005 - 1e-9);
  EXPECT_EQ(run.allocations, 0);
}

TEST(Cell, ATrackingErrorWithLatencyBrakesWithinTheLimitsAndEnablingResumes) {
  // One measurement of B 10 mrad off (tolerance 2 mrad), drives otherwise ideal. The command then follows
  // the measurements while B is brought to rest. With latency, a measurement answers an older command:
  // setting the command to it every cycle undid the last latency_cycles commands each time, and the command
  // swung between old and new states for ever (972 rad/s^2 at latency 1, found by a blind test); enabling
  // B again gave a new tracking error at once.
  for (int latency : {0, 1, 2}) {
    std::vector<JointVector> commands;
    bool faulted = false;
    int errors_after_enable = 0;
    const FaultRun run =
        run_with_plant(0.002, latency, 0.0, 900, [&](int k, Planner& planner, Plant& plant, CycleInput& in) {
          if (k > 0) commands.push_back(plant.sent[1].back());
          if (k == 100) in.robots[1].position[0] += 0.01;
          if (k == 101) faulted = planner.robot_status(1) == RobotStatus::TrackingError;
          if (k == 400) {
            EXPECT_EQ(planner.robot_status(1), RobotStatus::TrackingError) << "latency " << latency;
            EXPECT_EQ(planner.velocity(1), JointVector::Zero(6)) << "latency " << latency;  // brought to rest
            EXPECT_EQ(planner.set_enabled(1, true), PlannerStatus::Ok);
          }
          if (k > 400) errors_after_enable += planner.robot_status(1) == RobotStatus::TrackingError;
        });
    EXPECT_TRUE(faulted) << "latency " << latency;
    // From two cycles after the bad measurement (the command moves by its offset and back), every command
    // is within v_max and a_max of the previous ones (the planner's own bound, with rounding).
    const double t = recommended().cycle_time_s;
    for (std::size_t k = 103; k + 1 < 400; ++k) {
      for (int j = 0; j < 6; ++j) {
        const double v = (commands[k][j] - commands[k - 1][j]) / t;
        const double a = (commands[k + 1][j] - 2.0 * commands[k][j] + commands[k - 1][j]) / (t * t);
        ASSERT_LE(std::abs(v), 3.0 * (1.0 + 1e-9)) << "latency " << latency << " cycle " << k << " joint " << j;
        ASSERT_LE(std::abs(a), 15.0 * (1.0 + 1e-6) + 1e-6) << "latency " << latency << " cycle " << k << " joint " << j;
      }
    }
    EXPECT_EQ(errors_after_enable, 0) << "latency " << latency;
    EXPECT_EQ(run.last, PlannerStatus::Finished) << "latency " << latency;
    EXPECT_GE(run.worst.robots, 0.005 - 1e-9) << "latency " << latency;
    EXPECT_EQ(run.allocations, 0);
  }
}

TEST(Cell, EnablingADisabledRobotWithNoisyLatentMeasurementsIsNoTrackingError) {
  // Drives within 0.99 of the tolerance, fresh noise each cycle. Enabling synchronised the command with a
  // measurement that, with latency, is an old and noisy one; the next comparisons then saw up to twice the
  // noise (28 of 30 seeds faulted at latency 1). A noisy first measurement did the same at start-up.
  for (int latency : {0, 1, 2}) {
    for (unsigned seed = 0; seed < 10; ++seed) {
      int errors = 0;
      const FaultRun run =
          run_with_plant(0.002, latency, 0.00198, 700, [&](int k, Planner& planner, Plant& plant, CycleInput& in) {
            if (k == 0) {
              plant.rng.seed(seed);
              in.robots[0].position[1] += 0.00198;
            }
            if (k == 50) {
              EXPECT_EQ(planner.set_enabled(1, false), PlannerStatus::Ok);
            }
            if (k == 150) {
              EXPECT_EQ(planner.set_enabled(1, true), PlannerStatus::Ok);
            }
            for (int i = 0; i < 2; ++i) errors += planner.robot_status(i) == RobotStatus::TrackingError;
          });
      EXPECT_EQ(errors, 0) << "latency " << latency << " seed " << seed;
      EXPECT_EQ(run.last, PlannerStatus::Finished) << "latency " << latency << " seed " << seed;
      EXPECT_GE(run.worst.robots, 0.005 - 1e-9);
    }
  }
}

TEST(Cell, ARobotDisabledMidMotionHoldsAndTheOtherAvoidsIt) {
  std::vector<JointVector> held;
  const FaultRun run = run_with_plant(0.002, 0, 0.0, 700, [&](int k, Planner& planner, Plant& plant, CycleInput&) {
    if (k == 50) {
      EXPECT_EQ(planner.set_enabled(1, false), PlannerStatus::Ok);
    }
    if (k == 400) held.push_back(plant.actual[1]);
    if (k == 699) held.push_back(plant.actual[1]);
  });
  EXPECT_EQ(run.last_status[1], RobotStatus::Disabled);
  ASSERT_EQ(held.size(), 2u);
  EXPECT_EQ(held[0], held[1]);  // at rest
  EXPECT_GE(run.worst.robots, 0.005 - 1e-9);
  EXPECT_EQ(run.allocations, 0);
}

TEST(Cell, NaNInAMeasurementIsAnErrorOfThatRobotOnly) {
  const FaultRun run = run_with_plant(0.002, 0, 0.0, 200, [](int k, Planner&, Plant&, CycleInput& in) {
    if (k == 199) in.robots[0].position[2] = std::numeric_limits<double>::quiet_NaN();
  });
  EXPECT_EQ(run.last_status[0], RobotStatus::Error);
  EXPECT_FALSE(ssvplan::is_error(run.last_status[1]));
  EXPECT_EQ(run.last, PlannerStatus::Fault);
  EXPECT_EQ(run.allocations, 0);
}

TEST(Cell, AMeasurementOutsideTheJointLimitsIsAnErrorAndDoesNotSynchronise) {
  // Later measurements: joint 2 of A 1 rad past its upper limit (tolerance 2 mrad). The first one: the
  // command is not synchronised with it (A stays where it was), and A brakes.
  const FaultRun run = run_with_plant(0.002, 0, 0.0, 200, [](int k, Planner& planner, Plant&, CycleInput& in) {
    if (k == 199) in.robots[0].position[2] = planner.model(0).upper()[2] + 1.0;
  });
  EXPECT_EQ(run.last_status[0], RobotStatus::Error);
  EXPECT_FALSE(ssvplan::is_error(run.last_status[1]));
  EXPECT_EQ(run.allocations, 0);
  Planner planner(cell_robots(), recommended(0.002, 0), cell_obstacles());
  const JointVector start = planner.position(0);
  CycleInput input;
  CycleOutput output;
  input.robots[0].position = start;
  input.robots[0].position[1] = planner.model(0).lower()[1] - 0.01;
  input.robots[1].position = planner.position(1);
  EXPECT_EQ(planner.update(input, output), PlannerStatus::Fault);
  EXPECT_EQ(planner.robot_status(0), RobotStatus::Error);
  EXPECT_EQ(planner.position(0), start);  // braked at rest where it was, not moved to the measurement
  input.robots[0].position = start;
  input.robots[0].velocity = JointVector::Zero(start.size());
  input.robots[0].velocity[0] = 2.0 * planner.v_max(0)[0] * (1.0 + 1e-12);  // above twice v_max
  EXPECT_EQ(planner.update(input, output), PlannerStatus::Fault);
  EXPECT_EQ(planner.robot_status(0), RobotStatus::Error);
  EXPECT_EQ(planner.velocity(0), JointVector::Zero(start.size()));
  input.robots[0].velocity[0] = 2.0 * planner.v_max(0)[0];  // a valid measurement synchronises
  EXPECT_NE(planner.update(input, output), PlannerStatus::Fault);
  EXPECT_FALSE(ssvplan::is_error(planner.robot_status(0)));
}

TEST(Cell, LiveChangesAreRealTimeSafeAndTakeEffect) {
  for (PlannerMode mode : {PlannerMode::Ssv, PlannerMode::None, PlannerMode::StopAndWait, PlannerMode::ZoneBlocking}) {
    for (bool synchronized : {false, true}) {
      PlannerSettings settings = recommended(0.002, 0);  // the measurement below is the last command
      settings.mode = mode;
      settings.synchronized = synchronized;
      settings.zone.min = Eigen::Vector3d(0.40, -0.6, 0.0);
      settings.zone.max = Eigen::Vector3d(0.50, 0.6, 1.2);
      if (mode != PlannerMode::Ssv && mode != PlannerMode::StopAndWait) settings.guard = false;
      Planner planner(cell_robots(), settings, cell_obstacles());
      Eigen::Isometry3d far_pose = Eigen::Isometry3d::Identity();
      far_pose.translation() = Eigen::Vector3d(5.0, 5.0, 5.0);  // unreachable: the IK failure path
      CycleInput input;
      CycleOutput output;
      const long before = g_allocations.load();
      for (int k = 0; k < 300; ++k) {
        if (k == 20) {
          EXPECT_EQ(planner.set_speed_override(0, 0.5), PlannerStatus::Ok);
        }
        if (k == 30) {
          EXPECT_EQ(planner.set_task_priority(1, 3), PlannerStatus::Ok);
        }
        if (k == 40) {
          EXPECT_EQ(planner.set_goal_pose(1, far_pose), PlannerStatus::IkFailed);
        }
        if (k == 50) {
          EXPECT_EQ(planner.set_goal(1, deg({-30, -75.31, 100.67, 0, 64.64, 0})), PlannerStatus::Ok);
        }
        if (k == 60) {
          EXPECT_EQ(planner.set_tool_capsule(0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0.0),
                    PlannerStatus::Ok);
        }
        if (k == 70) {
          EXPECT_NE(planner.set_tool_capsule(0, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.08), 0.03),
                    PlannerStatus::ErrorInvalidInput);
        }
        if (k == 80) {
          EXPECT_EQ(planner.set_enabled(0, false), PlannerStatus::Ok);
        }
        if (k == 120) {
          EXPECT_EQ(planner.set_enabled(0, true), PlannerStatus::Ok);
        }
        if (k == 130) {
          EXPECT_EQ(planner.set_speed_override(0, 0.0), PlannerStatus::Ok);
        }
        if (k == 140) {
          EXPECT_EQ(planner.set_speed_override(0, 1.0), PlannerStatus::Ok);
        }
        for (int i = 0; i < 2; ++i) input.robots[static_cast<std::size_t>(i)].position = planner.position(i);
        EXPECT_FALSE(ssvplan::is_error(planner.update(input, output)));
        if (k == 100) {
          EXPECT_EQ(output.robots[0].status, RobotStatus::Disabled);
        }
        if (k == 135) {
          EXPECT_EQ(output.robots[0].status, RobotStatus::Waiting);
        }
      }
      EXPECT_EQ(g_allocations.load() - before, 0) << ssvplan::to_string(mode) << " sync " << synchronized;
      EXPECT_EQ(planner.task_priority(1), 3);
      EXPECT_EQ(planner.goal(1), deg({-30, -75.31, 100.67, 0, 64.64, 0}));
      // Bad arguments: a status, nothing changed.
      EXPECT_EQ(planner.set_speed_override(0, 1.5), PlannerStatus::ErrorInvalidInput);
      EXPECT_EQ(planner.set_goal(7, planner.goal(0)), PlannerStatus::ErrorInvalidInput);
      EXPECT_EQ(planner.set_tool_capsule(0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), -1.0),
                PlannerStatus::ErrorInvalidInput);
      // Beyond kMaxCoordinate (where the distances could overflow and read as far apart): refused, and
      // the tool the robot had is kept.
      const int capsules = planner.model(0).capsule_count();
      const ssvplan::Capsule tool = planner.model(0).capsule_local(capsules - 1);
      EXPECT_EQ(planner.set_tool_capsule(0, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 1e31), 0.05),
                PlannerStatus::ErrorInvalidInput);
      EXPECT_EQ(planner.set_tool_capsule(0, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.1), 1e31),
                PlannerStatus::ErrorInvalidInput);
      EXPECT_EQ(planner.model(0).capsule_count(), capsules);
      EXPECT_EQ(planner.model(0).capsule_local(capsules - 1).p1, tool.p1);
    }
  }
}

// A live goal closer to an obstacle than the construction allows is Rejected, without allocating and
// with the goal unchanged: with the guard below guard_margin_m + guard_escape_m (it could never let the
// robot rest there), without it in contact. A goal equal to the command (holding) is always taken.
TEST(Cell, LiveGoalAtAnObstacleIsRejected) {
  constexpr double kPi = 3.14159265358979323846;
  const std::vector<NamedObstacle> obstacles = cell_obstacles();
  for (bool guard : {true, false}) {
    PlannerSettings settings = recommended();
    if (!guard) {
      settings.mode = PlannerMode::None;
      settings.guard = false;
    }
    Planner planner(cell_robots(), settings, obstacles);
    const double need = guard ? settings.guard_margin_m + settings.guard_escape_m : 0.0;
    // Robot A's smallest clearance to the obstacles over its moving capsules, at joint vector q.
    const RobotModel& model = planner.model(0);
    RobotData at(model);
    const auto clearance = [&](const JointVector& q) {
      ssvplan::forward_kinematics(model, at, q);
      double low = std::numeric_limits<double>::infinity();
      for (int k = 0; k < at.capsule_count(); ++k) {
        if (model.capsule_fixed(k)) continue;
        for (const NamedObstacle& o : obstacles)
          low = std::min(low, ssvplan::capsule_obstacle_clearance(at.capsules()[k], o.shape).clearance);
      }
      return low;
    };
    // The shoulder tilted forward, 0.05 deg at a time, lowers the tool onto the table: the first joint
    // vector in contact, and the last one that clears `need` by less than 4 mm (with the guard: within
    // the margin and the escape, out of contact).
    JointVector q = planner.goal(0);
    JointVector in_contact = q;
    JointVector close = q;
    bool found_close = false;
    for (double shoulder = -75.26; shoulder < 0.0; shoulder += 0.05) {
      q[1] = shoulder * kPi / 180.0;
      const double c = clearance(q);
      if (c >= 0.0 && c < need) close = q, found_close = true;
      if (c < 0.0) {
        in_contact = q;
        break;
      }
    }
    ASSERT_LT(clearance(in_contact), 0.0);
    ASSERT_EQ(found_close, guard);
    const JointVector goal_before = planner.goal(0);
    const long before = g_allocations.load();
    EXPECT_EQ(planner.set_goal(0, in_contact), PlannerStatus::Rejected);
    if (guard) {
      EXPECT_EQ(planner.set_goal(0, close), PlannerStatus::Rejected);
    }
    EXPECT_EQ(g_allocations.load() - before, 0);
    EXPECT_EQ(planner.goal(0), goal_before);
    // Holding where the command is, and a goal that clears the obstacles: taken.
    EXPECT_EQ(planner.set_goal(0, planner.position(0)), PlannerStatus::Ok);
    EXPECT_EQ(planner.set_goal(0, goal_before), PlannerStatus::Ok);
    EXPECT_EQ(planner.goal(0), goal_before);
  }
}

// A robot descending onto a pick 15 mm above a fixture decelerates onto its goal and does not pass it:
// the lookahead must not extrapolate it into the fixture (which made the rule lift every approach).
TEST(Cell, TheLookaheadDoesNotExtrapolateARobotPastItsGoalIntoAFixture) {
  RobotModel model = RobotModel::from_description_file(kRobotFile, base(0.0, 0.0));
  model.set_tool_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.1), 0.04);
  const JointVector start = deg({0, -85, 100, 0, 75, 0});
  const JointVector goal = deg({0, -70, 105, 0, 55, 0});
  RobotData at_goal(model);
  ssvplan::forward_kinematics(model, at_goal, goal);
  const Capsule& tool = at_goal.capsules()[at_goal.capsule_count() - 1];
  const Eigen::Vector3d over = tool.p0.z() < tool.p1.z() ? tool.p0 : tool.p1;
  const double lowest = over.z() - tool.radius;
  const double top = lowest - 0.015;
  ASSERT_GT(top, 0.1);
  const std::vector<NamedObstacle> obstacles{
      {"fixture", Obstacle::box(Eigen::Vector3d(over.x(), over.y(), top - 0.05), Eigen::Vector3d(0.2, 0.2, 0.1))}};
  const JointVector v = JointVector::Constant(6, 3.0), acc = JointVector::Constant(6, 15.0);
  const auto arrival = [&](PlannerSettings settings, bool& modified) {
    Planner planner({PlannerRobot{"A", model, start, goal, v, acc, 0}}, settings, obstacles);
    modified = false;
    for (int k = 1; k < 2000; ++k) {
      const PlannerStatus status = planner.step();
      modified = modified || planner.diagnostics().robots[0].modified;
      if (status == PlannerStatus::Finished) return k;
    }
    return -1;
  };
  PlannerSettings none;
  none.mode = PlannerMode::None;
  bool modified = false;
  const int straight = arrival(none, modified);
  ASSERT_GT(straight, 0);
  const PlannerSettings r = recommended();
  ASSERT_GT(r.lookahead_s, 0.0);
  const int with_lookahead = arrival(r, modified);
  EXPECT_FALSE(modified);
  EXPECT_LE(with_lookahead, straight + 2);
}

// The KR6's L1 capsule (the column on link 1, 25 mm off joint 1's axis at its top) is moved only by
// joint 1: a via point for the tool cannot move it away from an obstacle. Turning from +y to -y past a
// shelf beside the column would bring L1 within 2 mm of it (the motion comes closer than the guard's
// margin, so the rule's activation is min(d_act, the goal's clearance)). The ssv rule leaves L1 to the
// guard (no via point for it; such pushes failed their IK for ever with a fitted column off its axis),
// and the guard keeps the margin. The same shelf at the wrist's height is still avoided by the rule.
TEST(Cell, TheSsvRuleLeavesCapsulesOnlyTheFirstJointMovesToTheGuard) {
  RobotModel model = RobotModel::from_description_file(kRobotFile, base(0.0, 0.0));
  const JointVector start = deg({-90, -90, 90, 0, 90, 0});
  const JointVector goal = deg({90, -90, 90, 0, 90, 0});
  const JointVector v = JointVector::Constant(6, 3.0), acc = JointVector::Constant(6, 15.0);
  const int l1 = 1;
  ASSERT_EQ(model.capsule_name(l1), "L1");
  ASSERT_FALSE(model.capsule_fixed(l1));
  const auto shelf_at = [](double x, double z) {
    return std::vector<NamedObstacle>{
        {"shelf", Obstacle::box(Eigen::Vector3d(x + 0.15, 0.0, z), Eigen::Vector3d(0.3, 0.2, 0.05))}};
  };
  {
    const std::vector<NamedObstacle> shelf = shelf_at(0.182, 0.325);
    RobotData at(model);
    ssvplan::forward_kinematics(model, at, deg({0, -90, 90, 0, 90, 0}));
    const double passing = ssvplan::capsule_obstacle_clearance(at.capsules()[l1], shelf[0].shape).clearance;
    ASSERT_LT(passing, 0.004);  // on the way, L1 passes the shelf closer than the margin
    // The goal is set live: at setup, a way the guard can never let the robot through is refused.
    Planner planner({PlannerRobot{"A", model, start, start, v, acc, 0}}, recommended(), shelf);
    ASSERT_EQ(planner.set_goal(0, goal), ssvplan::PlannerStatus::Ok);
    int below = 0;
    for (int k = 0; k < 1500; ++k) {
      planner.step();
      const auto& rd = planner.diagnostics().robots[0];
      EXPECT_GE(rd.obstacle_clearance_m, planner.settings().guard_margin_m - 1e-9) << "cycle " << k;
      if (rd.obstacle_capsule == l1 && rd.obstacle_clearance_m < planner.settings().activation_margin_m) {
        ++below;
        EXPECT_FALSE(rd.obstacle_conflict) << "cycle " << k;
      }
    }
    EXPECT_GT(below, 0);
  }
  {
    // A shelf the wrist passes over instead (L1 far from it): the rule pushes.
    Planner planner({PlannerRobot{"A", model, start, goal, v, acc, 0}}, recommended(), shelf_at(0.30, 0.60));
    bool pushed = false;
    for (int k = 0; k < 1500; ++k) {
      planner.step();
      const auto& rd = planner.diagnostics().robots[0];
      EXPECT_GE(rd.obstacle_clearance_m, planner.settings().guard_margin_m - 1e-9) << "cycle " << k;
      pushed = pushed || (rd.obstacle_conflict && rd.obstacle_capsule != l1);
    }
    EXPECT_TRUE(pushed);
  }
}

// Sensing answers most capsule-obstacle queries with a lower bound (the last exact clearance minus how far
// the capsule can have moved since, or the midpoint bound) and queries exactly only where the answer can
// matter. The reported clearances must stay exact below obstacle_clearance_exact_below(d_act) and never
// exceed the exact value, across live tool changes, a new goal and a reset.
TEST(Cell, ObstacleClearancesAreExactBelowFarAndLowerBoundsAbove) {
  int exact_checks = 0;
  int bound_checks = 0;
  // The cell, and a cell whose obstacles (a box and a sphere) stay 0.3-1 m away.
  const double exact_below = ssvplan::obstacle_clearance_exact_below(recommended().activation_margin_m);
  const std::vector<std::vector<NamedObstacle>> cells = {
      cell_obstacles(),
      {{"far box", Obstacle::box(Eigen::Vector3d(0.45, 1.5, 0.6), Eigen::Vector3d(0.6, 0.6, 1.2),
                                 Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix())},
       {"far sphere", Obstacle::sphere(Eigen::Vector3d(0.45, -1.4, 0.9), 0.2)}}};
  for (const std::vector<NamedObstacle>& obstacles : cells) {
    Planner planner(cell_robots(), recommended(0.002, 1), obstacles);
    CycleInput input;
    CycleOutput output;
    for (int k = 0; k < 900; ++k) {
      if (k == 60) {
        EXPECT_EQ(planner.set_tool_capsule(0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0.0),
                  PlannerStatus::Ok);
      }
      if (k == 90) planner.set_tool_capsule(0, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.12), 0.05);
      if (k == 200) {
        EXPECT_EQ(planner.set_goal(1, deg({-30, -75.31, 100.67, 0, 64.64, 0})), PlannerStatus::Ok);
      }
      if (k == 450) planner.reset();
      std::vector<JointVector> q;
      for (int i = 0; i < 2; ++i) {
        q.push_back(planner.position(i));
        input.robots[static_cast<std::size_t>(i)].position = planner.position(i);
      }
      ASSERT_FALSE(ssvplan::is_error(planner.update(input, output)));
      double all = std::numeric_limits<double>::infinity();
      for (int i = 0; i < 2; ++i) {
        RobotData data(planner.model(i));
        ssvplan::forward_kinematics(planner.model(i), data, q[static_cast<std::size_t>(i)]);
        double exact = std::numeric_limits<double>::infinity();
        for (const NamedObstacle& o : obstacles)
          for (int c = 0; c < data.capsule_count(); ++c)
            if (planner.model(i).capsule_frame(c) >= 0)
              exact = std::min(exact, ssvplan::capsule_obstacle_clearance(data.capsules()[c], o.shape).clearance);
        const double reported = planner.diagnostics().robots[static_cast<std::size_t>(i)].obstacle_clearance_m;
        if (exact < exact_below) {
          EXPECT_EQ(reported, exact) << "cycle " << k << " robot " << i;
          ++exact_checks;
        } else {
          EXPECT_LE(reported, exact) << "cycle " << k << " robot " << i;
          EXPECT_GE(reported, exact_below) << "cycle " << k << " robot " << i;
          ++bound_checks;
        }
        all = std::min(all, exact);
      }
      if (all < exact_below) {
        EXPECT_EQ(planner.diagnostics().min_obstacle_clearance_m, all) << "cycle " << k;
      }
    }
  }
  EXPECT_GT(exact_checks, 100);  // the test sees both cases
  EXPECT_GT(bound_checks, 0);
}

// The guard's robot-obstacle proof by brute force: in seeded random cells (the cell plus a random sphere
// and a random oriented box near the paths), from every third committed state all robots are braked to
// rest (brake_axis_step) and the braking is sampled 4 times per cycle: no moving capsule comes closer
// than the margin to an obstacle. The proof starts from sensing's lower bounds and checks only the
// capsule-obstacle pairs those do not clear, so this checks that nothing it skipped mattered.
TEST(Cell, BrakingFromEveryCheckedStateKeepsTheMarginToRandomObstacles) {
  std::mt19937 rng(2026);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const auto near_paths = [&] {
    return Eigen::Vector3d(0.9 * unit(rng), -0.6 + 0.9 * unit(rng), 0.55 + 0.35 * unit(rng));
  };
  int cells = 0;
  int checks = 0;
  double worst = std::numeric_limits<double>::infinity();
  for (int trial = 0; trial < 40 && cells < 12; ++trial) {
    std::vector<NamedObstacle> obstacles = cell_obstacles();
    obstacles.push_back({"ball", Obstacle::sphere(near_paths(), 0.03 + 0.05 * unit(rng))});
    const Eigen::Vector3d size(0.05 + 0.15 * unit(rng), 0.05 + 0.15 * unit(rng), 0.05 + 0.15 * unit(rng));
    obstacles.push_back({"block", Obstacle::box(near_paths(), size, random_rotation(rng))});
    std::unique_ptr<Planner> made;
    try {
      made = std::make_unique<Planner>(cell_robots(), recommended(), obstacles);
    } catch (const std::invalid_argument&) {
      continue;  // a start or goal in contact with the new obstacles
    }
    ++cells;
    Planner& planner = *made;
    const double T = planner.settings().cycle_time_s;
    for (int k = 0; k < 500; ++k) {
      const PlannerStatus status = planner.step();
      ASSERT_FALSE(ssvplan::is_error(status));
      if (k % 3 == 0) {
        std::vector<JointVector> x, v, q(2);
        for (int i = 0; i < 2; ++i) {
          x.push_back(planner.position(i));
          v.push_back(planner.velocity(i));
        }
        for (bool rest = false; !rest;) {
          rest = true;
          std::vector<JointVector> x1 = x, v1 = v;
          for (std::size_t i = 0; i < 2; ++i)
            for (int j = 0; j < x[i].size(); ++j) {
              const ssvplan::AxisFilterOutput o =
                  ssvplan::brake_axis_step(x[i][j], v[i][j], T, planner.a_max(static_cast<int>(i))[j]);
              x1[i][j] = o.position;
              v1[i][j] = o.velocity;
              rest = rest && o.velocity == 0.0;
            }
          for (int s = 1; s <= 4; ++s) {
            const double t = T * s / 4.0;
            for (std::size_t i = 0; i < 2; ++i) q[i] = x[i] + v[i] * t + 0.5 * t * t * ((v1[i] - v[i]) / T);
            worst = std::min(worst, measure(planner, obstacles, q).obstacles);
            ++checks;
          }
          x = x1;
          v = v1;
        }
      }
      if (status == PlannerStatus::Finished) break;
    }
  }
  std::printf("random obstacles: %d cells, %d braking samples, closest %.4f m\n", cells, checks, worst);
  EXPECT_GE(cells, 8);
  EXPECT_GT(checks, 1000);
  EXPECT_GE(worst, 0.005 - 1e-9);
}

TEST(Cell, PresetsAreDefinedOnceAndUnknownNamesAreRefused) {
  const PlannerSettings paper = PlannerSettings::preset("paper");
  EXPECT_EQ(paper.activation_margin_m, PlannerSettings{}.activation_margin_m);
  EXPECT_FALSE(paper.guard);
  const PlannerSettings r = PlannerSettings::preset("recommended");
  EXPECT_TRUE(r.guard);
  EXPECT_GT(r.activation_margin_m, r.guard_margin_m);
  EXPECT_EQ(r.priority_rule, ssvplan::PriorityRule::TaskThenGoalBlockingThenGoalDistance);
  EXPECT_THROW(PlannerSettings::preset("fast"), std::invalid_argument);
}

}  // namespace
