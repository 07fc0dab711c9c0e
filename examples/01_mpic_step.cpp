// Build a robot model and an MPIC, push the command toward a position bound and watch it hold.
//   ./01_mpic_step path/to/ur5_robot.urdf
#include <cstdio>
#include <mpic/mpic.hpp>
#include <mpic/robot_model.hpp>

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s URDF\n", argv[0]);
    return 2;
  }
  mpic::RobotModel robot(argv[1], "tool0");
  mpic::Vector6d q;
  q << 0.0, -1.2, 1.4, -1.77, -1.57, 0.0;
  Eigen::Vector3d p0;
  Eigen::Matrix3d R0;
  robot.forwardKinematics(q, p0, R0);

  mpic::MpicParameters params;                            // the paper's experiment values: Ts = 2 ms, Np = 10
  params.constraints.position_upper.x() = p0.x() + 0.01;  // a wall 1 cm ahead in +x
  mpic::Mpic mpic(params);
  mpic.reset(p0);

  mpic::MpicInput in = mpic.makeInput();
  mpic::MpicOutput out = mpic.makeOutput();
  in.holdReference(p0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  in.f_ext = Eigen::Vector3d(20.0, 0.0, 0.0);  // a person pushes 20 N toward the wall
  double worst = 0.0;
  for (int k = 0; k < 1000; ++k) {  // 2 s
    mpic.update(in, out);
    worst = std::max(worst, out.command.p.x() - params.constraints.position_upper.x());
  }
  std::printf("p_c,x - bound = %.3e m (IC would settle 20/500 - 0.01 = 3.0e-02 m beyond)\n",
              out.command.p.x() - params.constraints.position_upper.x());
  std::printf("status %s, %d iterations, %.1f us\n", mpic::toString(out.status), out.info.iterations,
              out.info.solve_time_us);
  return worst <= 1e-9 ? 0 : 1;
}
