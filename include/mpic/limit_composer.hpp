// The limit composer: the MPIC's constraint rows, fixed at configuration (the user's, the reach sphere, a PFL speed
// row, one keep-out row per facet and tracked person), and their values every cycle from every source (the user's
// moving limits, the caller's speed limit, ISO/TS 15066 PFL and SSM, the measured speed fed back).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "mpic/controller_io.hpp"
#include "mpic/controller_parameters.hpp"
#include "mpic/robot_model.hpp"

namespace mpic {

/// What the composer reads of the arm each cycle.
struct ArmState {
  const Matrix6J& J;                //!< TCP Jacobian at q
  const VectorJ& q;                 //!< accepted joint position [rad]
  const VectorJ& qd;                //!< accepted joint velocity [rad/s]
  const Eigen::Vector3d& p_tcp;     //!< FK(q) [m]
  const CartesianCommand& command;  //!< the command sent last cycle
};

class LimitComposer {
 public:
  LimitComposer() = default;
  /// The rows: params.mpic.constraints, then the reach sphere of `model` as an inscribed polytope (unless
  /// safety.reach_margin < 0), the PFL half-space along pfl.direction, and ssm.points × norm_facets keep-outs.
  /// Throws MpicError (a reach margin beyond the arm's reach). `model` must outlive the composer.
  LimitComposer(const ControllerParameters& params, RobotModel& model);

  /// This cycle's values into in.limits and in.speed_limit: the user's (empty fields: the configured values; a
  /// rejected field keeps the last), the speed limit of every source, the PFL row and the keep-outs. The figures of
  /// PFL and SSM go to out (pfl_speed_limit, effective_mass, separation, ssm_speed_limit, speed_limit). Returns
  /// kInputLimits / kInputHumans for what it rejected.
  unsigned compose(const ControllerReference& ref, const ArmState& arm, MpicInput& in, ControllerOutput& out);

  /// The rows as configured (what the MPIC enforces).
  const ConstraintParameters& constraints() const { return constraints_; }
  /// Their values at step 1 of the last cycle.
  const ConstraintParameters& current() const { return current_; }
  /// The norm polytopes' offset (their inscribed radius is 1 / offset of the circumscribed one).
  double polytopeOffset() const { return polytope_offset_; }

 private:
  /// The user's levels and half-spaces (empty: configured; rejected: kept) into v.
  unsigned userValues(const ControllerReference& ref, ConstraintValues& v) const;
  /// ISO/TS 15066 PFL: the row along its direction, or the limit in every direction (lowers `limit`).
  void pfl(const ArmState& arm, const Eigen::Vector3d& v_tcp, double& limit, ConstraintValues& v,
           ControllerOutput& out);
  /// ISO/TS 15066 SSM: the speed limit of the nearest person (lowers `limit`) and the keep-out rows.
  unsigned ssm(const ControllerReference& ref, const ArmState& arm, double& limit, ConstraintValues& v,
               ControllerOutput& out);
  /// The fastest inward rate of the user's levels and half-spaces over the preview [m/s].
  double followRate(const ConstraintValues& v) const;

  RobotModel* model_ = nullptr;
  double period_ = kDefaultPeriod;
  int Np_ = kDefaultHorizon;
  ConstraintParameters user_;  // mpic.constraints as the user gave them
  SafetyParameters safety_;
  PflParameters pfl_;
  SsmParameters ssm_;
  ConstraintParameters constraints_, current_;
  int user_halfspaces_ = 0, user_velocity_halfspaces_ = 0;  // the user's rows come first
  double polytope_offset_ = 1.0;                            // of the norm-limit polytopes
  std::vector<Eigen::Vector3d> polytope_normals_;           // their facets: the keep-out planes' normals
  std::vector<int> keep_out_facet_;                         // per tracked point, the facet in use
  Eigen::Matrix3Xd humans_, human_v_;                       // the last accepted human points and velocities
};

}  // namespace mpic
