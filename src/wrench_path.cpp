#include "mpic/wrench_path.hpp"

#include <Eigen/Geometry>
#include <cmath>

namespace mpic {

void WrenchParameters::validate(const std::string& prefix) const {
  validateFields(*this, prefix);
}

void WrenchPath::reset() {
  filt_f_.setZero();
  filt_m_.setZero();
  started_ = false;
}

void WrenchPath::process(const Vector6d& raw, const Eigen::Matrix3d& R_tcp, const RobotModel& model) {
  const WrenchParameters& w = params_;
  Eigen::Vector3d f, m;
  if (w.source == WrenchSource::Sensor && w.sensor_frame) {
    // Sensor axes in the base frame; the sensor sits at the flange, the TCP at the model's tool offset.
    const Eigen::Matrix3d R_s = R_tcp * model.toolOffsetRotation().transpose();
    const Eigen::Vector3d weight = R_s.transpose() * (w.tool_mass * w.gravity);  // tool weight, sensor axes
    const Eigen::Vector3d F = raw.head<3>() - w.bias.head<3>() - weight;
    const Eigen::Vector3d Ms = raw.tail<3>() - w.bias.tail<3>() - w.tool_com.cross(weight);
    f = R_s * F;
    m = R_s * (Ms - model.toolOffsetPosition().cross(F));  // moment about the TCP
  } else if (w.source == WrenchSource::Observer) {         // its own bias, taken at rest (MomentumObserver)
    f = raw.head<3>();
    m = raw.tail<3>();
  } else {
    f = raw.head<3>() - w.bias.head<3>();
    m = raw.tail<3>() - w.bias.tail<3>();
  }
  if (w.cutoff_frequency > 0.0 && started_) {
    const double alpha = 1.0 - std::exp(-2.0 * M_PI * w.cutoff_frequency * period_);
    filt_f_ += alpha * (f - filt_f_);
    filt_m_ += alpha * (m - filt_m_);
  } else {
    filt_f_ = f;
    filt_m_ = m;
    started_ = true;
  }
}

VectorJ WrenchPath::feedforwardTorque(const Matrix6J& J, const Eigen::Vector3d& f, const Eigen::Vector3d& m) const {
  Vector6d w;
  w << f, m;
  const double f_max = params_.feedforward_limit;
  if (w.head<3>().norm() > f_max) w.head<3>() *= f_max / w.head<3>().norm();
  if (w.tail<3>().norm() > 0.1 * f_max) w.tail<3>() *= 0.1 * f_max / w.tail<3>().norm();
  return J.transpose() * w;
}

}  // namespace mpic
