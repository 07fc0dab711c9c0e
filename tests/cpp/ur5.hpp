// The UR5 the controller tests run on: example-robot-data's URDF with the TCP 15 cm beyond the flange (a tool
// where the F/T sensor sits), and a working pose of the arm.
#pragma once

#include <mpic/robot_model.hpp>

namespace mpic_test {

inline mpic::RobotModel ur5WithTool() {
  mpic::RobotModel m(MPIC_UR5_URDF, "tool0");
  m.setToolOffset(Eigen::Vector3d(0.0, 0.0, 0.15));
  return m;
}

/// Elbow up, the tool pointing down, well inside the joint limits [rad].
inline mpic::Vector6d workPose() {
  return (mpic::Vector6d() << 0.3, -1.2, 1.6, -1.9, -1.57, 0.0).finished();
}

}  // namespace mpic_test
