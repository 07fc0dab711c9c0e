#include "mpic/cartesian_stage.hpp"

#include <algorithm>

namespace mpic {

namespace {

/// The MPIC (Sec. 3): the bounds hold on the command.
class MpicStage final : public CartesianStage {
 public:
  MpicStage(const MpicParameters& params, double period) : mpic_(params, period), out_(params.Np) {}
  void reset(const Eigen::Vector3d& p, const Eigen::Vector3d& v) override { mpic_.reset(p, v); }
  Status update(const MpicInput& in, const ConstraintParameters& /*bounds*/, CartesianCommand& command,
                SolverInfo& info) override {
    const Status status = mpic_.update(in, out_);
    command = out_.command;
    info = out_.info;
    return status;
  }
  Status brake(const CartesianCommand& /*sent*/, double /*acceleration_limit*/, CartesianCommand& command,
               SolverInfo& info) override {
    // The constraint values of the last cycle before the stop stay: a stopped arm is not moved by a wall (nor
    // turned away from a person) while a sensor it would move by is in doubt.
    const Status status = mpic_.brake(out_);
    command = out_.command;
    info = out_.info;
    return status;
  }
  void correct(const Eigen::Vector3d& p, const Eigen::Vector3d& v) override { mpic_.correct(p, v); }
  void setImpedance(const ImpedanceParameters& impedance, const Eigen::Matrix3d& R, double ramp_time) override {
    mpic_.setImpedance(impedance, R, ramp_time);
  }
  const ImpedanceParameters& impedance() const override { return mpic_.parameters().impedance; }
  bool rampStep(Eigen::Vector3d& dM, Eigen::Vector3d& dK) const override { return mpic_.rampStep(dM, dK); }
  void setRampPace(double pace) override { mpic_.setRampPace(pace); }
  Eigen::Vector3d predictedForce(const Eigen::Vector3d& /*measured*/) const override {
    return out_.planned_f.col(out_.planned_f.cols() - 1);
  }
  const Mpic* mpic() const override { return &mpic_; }

 private:
  Mpic mpic_;
  MpicOutput out_;
};

/// Plain impedance control (Eq. 6) at the reference's first step, optionally clipped to the bounds.
class ImpedanceStage final : public CartesianStage {
 public:
  ImpedanceStage(const ImpedanceParameters& params, double period, bool clamped)
      : ic_(params, period), clamped_(clamped) {}
  void reset(const Eigen::Vector3d& p, const Eigen::Vector3d& v) override { ic_.reset(p, v); }
  Status update(const MpicInput& in, const ConstraintParameters& bounds, CartesianCommand& command,
                SolverInfo& info) override {
    const Status status = ic_.update(in.f_ext, in.p_d.col(0), in.v_d.col(0), in.a_d.col(0), command);
    info = SolverInfo{};
    if (clamped_) clampToBounds(command, bounds);
    return status;
  }
  Status brake(const CartesianCommand& sent, double acceleration_limit, CartesianCommand& command,
               SolverInfo& info) override {
    // The clamped law's own state is not what it sent: stop from the command that left the controller.
    ic_.correct(sent.p, sent.v);
    ic_.brake(acceleration_limit, command);
    info = SolverInfo{};
    return Status::Solved;
  }
  void correct(const Eigen::Vector3d& p, const Eigen::Vector3d& v) override { ic_.correct(p, v); }
  void setImpedance(const ImpedanceParameters& impedance, const Eigen::Matrix3d& /*R*/, double /*ramp*/) override {
    ic_.setImpedance(impedance);
  }
  const ImpedanceParameters& impedance() const override { return ic_.model().parameters(); }

 private:
  ImpedanceController ic_;
  bool clamped_;
};

}  // namespace

std::unique_ptr<CartesianStage> makeCartesianStage(const ControllerParameters& params,
                                                   const ConstraintParameters& constraints) {
  if (params.cartesian_law == CartesianLaw::Mpic) {
    MpicParameters mpic = params.mpic;
    mpic.constraints = constraints;
    return std::make_unique<MpicStage>(mpic, params.period);
  }
  return std::make_unique<ImpedanceStage>(params.mpic.impedance, params.period,
                                          params.cartesian_law == CartesianLaw::ClampedImpedance);
}

void clampToBounds(CartesianCommand& c, const ConstraintParameters& b) {
  for (int i = 0; i < 3; ++i) {
    if (c.p[i] > b.position_upper[i]) {
      c.p[i] = b.position_upper[i];
      c.v[i] = std::min(c.v[i], 0.0);
    } else if (c.p[i] < b.position_lower[i]) {
      c.p[i] = b.position_lower[i];
      c.v[i] = std::max(c.v[i], 0.0);
    }
    c.v[i] = std::min(std::max(c.v[i], b.velocity_lower[i]), b.velocity_upper[i]);
  }
  for (const HalfSpace& h : b.halfspaces) {
    const Eigen::Vector3d n = h.n.normalized();
    const double excess = n.dot(c.p) - h.d / h.n.norm();
    if (excess > 0.0) {
      c.p -= excess * n;
      const double vn = n.dot(c.v);
      if (vn > 0.0) c.v -= vn * n;
    }
  }
  detail::clampNorm(c.v, b.speed_limit);
}

}  // namespace mpic
