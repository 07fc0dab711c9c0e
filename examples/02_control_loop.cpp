// The full controller in a loop on a rigid-body plant (Pinocchio forward dynamics at 1 kHz) with a tool
// heavier than the controller believes and joint friction it does not know; a 20 N push toward a wall.
//   ./02_control_loop path/to/ur5_robot.urdf
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mpic/controller.hpp>

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s URDF\n", argv[0]);
    return 2;
  }
  mpic::RobotModel robot(argv[1], "tool0");
  robot.setToolOffset(Eigen::Vector3d(0.0, 0.0, 0.15));  // TCP 15 cm beyond the flange (F/T sensor)
  mpic::RobotModel plant = robot;                        // the "real" arm
  plant.addToolPayload(1.0, Eigen::Vector3d(0.0, 0.0, 0.08));

  mpic::Vector6d q, qd = mpic::Vector6d::Zero();
  q << 0.3, -1.2, 1.6, -1.9, -1.57, 0.0;
  Eigen::Vector3d p0;
  Eigen::Matrix3d R0;
  robot.forwardKinematics(q, p0, R0);

  mpic::ControllerParameters params;  // MPIC + ADRC, paper defaults, period = 2 ms
  params.mpic.constraints.position_upper.x() = p0.x() + 0.01;
  mpic::Controller controller(robot, params);  // configure: validates, copies the model, allocates
  controller.reset(0.0, q, qd);
  mpic::ControllerReference ref = controller.makeReference();
  ref.holdReference(p0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  ref.R_d = R0;
  mpic::ControllerOutput out = controller.makeOutput();

  const double wall = p0.x() + 0.01;
  double worst_cmd = -1.0, worst_tcp = -1.0, worst_us = 0.0;
  for (int k = 1; k <= 2000; ++k) {  // 4 s
    const double t = k * controller.period();
    const Eigen::Vector3d push(20.0 * std::clamp((t - 0.5) / 0.5, 0.0, 1.0), 0.0, 0.0);  // base frame [N]
    Eigen::Vector3d tcp;
    Eigen::Matrix3d R;
    plant.forwardKinematics(q, tcp, R);
    mpic::Vector6d wrench;  // as the wrist sensor reads it: sensor axes, moment about the flange
    wrench << R.transpose() * push, Eigen::Vector3d(0, 0, 0.15).cross(R.transpose() * push);
    controller.update(t, q, qd, wrench, ref, out);  // real time: allocates nothing, never throws
    worst_cmd = std::max(worst_cmd, out.cartesian.p.x() - wall);
    worst_tcp = std::max(worst_tcp, tcp.x() - wall);
    worst_us = std::max(worst_us, out.update_time_us);
    for (int s = 0; s < 2; ++s) {
      mpic::Vector6d wrench_base;
      wrench_base << push, Eigen::Vector3d::Zero();
      const mpic::Vector6d tau_ext = plant.jacobian(q).transpose() * wrench_base;
      mpic::Vector6d friction = qd;
      for (int i = 0; i < 6; ++i) friction[i] += 0.8 * std::tanh(qd[i] / 0.005);
      qd += 0.001 * plant.forwardDynamics(q, qd, out.tau + tau_ext - friction);
      q += 0.001 * qd;
    }
  }
  std::printf("command p_c,x - wall: %+.2e m (max), TCP - wall: %+.2e m (max), status %s, slowest update %.0f us\n",
              worst_cmd, worst_tcp, mpic::toString(out.status), worst_us);
  return (worst_cmd <= 1e-9 && worst_tcp < 1e-3) ? 0 : 1;
}
