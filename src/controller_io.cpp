#include "mpic/controller_io.hpp"

namespace mpic {

ControllerReference::ControllerReference(int Np)
    : p_d(Eigen::Matrix3Xd::Zero(3, Np)), v_d(Eigen::Matrix3Xd::Zero(3, Np)), a_d(Eigen::Matrix3Xd::Zero(3, Np)) {}

void ControllerReference::holdReference(const Eigen::Vector3d& p, const Eigen::Vector3d& v, const Eigen::Vector3d& a) {
  p_d.colwise() = p;
  v_d.colwise() = v;
  a_d.colwise() = a;
}

ControllerStatus cycleStatus(bool faulted, unsigned rejected_inputs, Status cartesian, bool joint_limited,
                             double dls_damping, bool torque_saturated) {
  if (faulted) return ControllerStatus::Fault;
  if (rejected_inputs != 0) return ControllerStatus::InvalidInput;
  if (cartesian == Status::Infeasible || cartesian == Status::MaxIterations || cartesian == Status::OverBudget)
    return ControllerStatus::Fallback;
  if (cartesian == Status::SolvedSoft) return ControllerStatus::Recovering;
  if (joint_limited) return ControllerStatus::JointLimited;
  if (dls_damping > 0.0) return ControllerStatus::NearSingularity;
  if (torque_saturated) return ControllerStatus::TorqueSaturated;
  return ControllerStatus::Ok;
}

}  // namespace mpic
