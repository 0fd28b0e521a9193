// Minimal consumer of the installed package: one capsule-set clearance query, checked; a robot from a
// URDF string; and the installed robot library's KR6 R700 sixx (ssvplan_ROBOTS_DIR) in a planner.
#include <array>
#include <cmath>
#include <cstdio>
#include <string>

#include <ssvplan/planner.hpp>
#include <ssvplan/robot_model.hpp>
#include <ssvplan/ssvplan.hpp>
#include <ssvplan/version.hpp>

int main() {
  const std::array<ssvplan::Capsule, 2> arm_a{
      {{{0, 0, 0.4}, {0.6, 0, 0.5}, 0.08}, {{0.6, 0, 0.5}, {0.9, 0.1, 0.4}, 0.05}}};
  const std::array<ssvplan::Capsule, 1> arm_b{{{{0.9, -0.5, 0.4}, {0.9, 0.5, 0.4}, 0.05}}};
  ssvplan::ClearanceResult result;
  const ssvplan::Result status = ssvplan::min_clearance(arm_a, arm_b, result);
  std::printf("ssvplan %s: %s, clearance %.6f m between capsules %d and %d\n", ssvplan::version(),
              ssvplan::to_string(status), result.clearance, result.index_a, result.index_b);
  if (status != ssvplan::Result::Ok || !(result.clearance < 0.0)) return 1;

  // ssvplan::kinematics: proves its private KDL/urdfdom/toml++ dependencies resolve when installed.
  const ssvplan::RobotModel robot = ssvplan::RobotModel::from_urdf_string(
      R"(<robot name="one"><link name="a"/><link name="b"/>
         <joint name="j" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.5" rpy="0 0 0"/>
         <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>)",
      "a", "b");
  ssvplan::RobotData data(robot);
  const ssvplan::Result fk = ssvplan::forward_kinematics(robot, data, ssvplan::JointVector::Constant(1, 0.5));
  std::printf("robot '%s': %s, tool at z = %.3f m\n", robot.name().c_str(), ssvplan::to_string(fk),
              data.tool_pose().translation().z());
  if (fk != ssvplan::Result::Ok || data.tool_pose().translation().z() != 0.5) return 1;

  // The robot library installed with the package: one robot to a goal 40 degrees round joint 1.
  const ssvplan::RobotModel kr6 =
      ssvplan::RobotModel::from_description_file(std::string(SSVPLAN_ROBOTS_DIR) + "/kr6r700sixx.toml");
  ssvplan::JointVector start(6), goal(6);
  start << 0.0, -1.3, 1.75, 0.0, 1.1, 0.0;
  goal = start;
  goal[0] = 40.0 * 3.14159265358979323846 / 180.0;
  // v_max: the URDF's; a_max: a URDF has none, so it is given.
  ssvplan::Planner planner(
      {ssvplan::PlannerRobot{"A", kr6, start, goal, {}, ssvplan::JointVector::Constant(6, 10.0), 0}},
      ssvplan::PlannerSettings::preset("recommended"));
  ssvplan::PlannerStatus status_of_run = ssvplan::PlannerStatus::Ok;
  int cycles = 0;
  for (; cycles < 2000 && status_of_run != ssvplan::PlannerStatus::Finished; ++cycles) status_of_run = planner.step();
  std::printf("robot '%s' (%d capsules) from %s: %s after %d cycles\n", kr6.name().c_str(), kr6.capsule_count(),
              SSVPLAN_ROBOTS_DIR, ssvplan::to_string(status_of_run), cycles);
  return status_of_run == ssvplan::PlannerStatus::Finished ? 0 : 1;
}
