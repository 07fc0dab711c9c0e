// The contact's spring and damper, estimated online from the measured force and the arm's motion, for the MPIC's
// prediction of the force over its horizon (MpicInput::environment; spec §12, docs/contact-model.md).
#pragma once

#include <Eigen/Core>
#include <array>

#include "mpic/fields.hpp"
#include "mpic/mpic.hpp"

namespace mpic {

/// Per axis (base frame), while the measured force along it exceeds contact_force: recursive least squares with
/// forgetting on f = c − K_e (p − p_0) − D_e v (p_0 the TCP where the contact began, c the force there), updated while
/// the TCP moves along the axis faster than `excitation` (a still arm says nothing of a stiffness; the estimate is
/// held). The TCP's position and velocity pass the same first-order low-pass as the force did (the wrench path's
/// cutoff), so the lag of the filtered force is not read as a spring or damper. The least squares run unconstrained;
/// what the MPIC gets is their estimate within [0, stiffness_max] × [0, damping_max] (a push that the arm yields to
/// reads as a negative stiffness: no spring, 0). The estimate is trusted once `settle` updates are in and its standard
/// error (the covariance times the residuals' variance, both forgetting alike) is within `trust` of it: then the MPIC
/// gets it, and keeps the last trusted one while a later stretch is not (an impact's bounce, a slip); until the first,
/// stiffness_prior (0: no model yet). Below release_force the contact is lost and the estimate reset: the MPIC's
/// prediction is then exactly the constant-force one.
struct ContactParameters {
#define MPIC_CONTACT_FIELDS(F)                                                                                        \
  F(bool, enabled, true, Range{}, "", "estimate the contact's stiffness and damping and give them to the MPIC")       \
  F(double, contact_force, 5.0, Range::above(0), "N", "an axis is in contact from this force along it on")            \
  F(double, release_force, 2.0, Range::atLeast(0), "N", "... and out of contact below this (the estimate reset)")     \
  F(double, forgetting, 0.95, Range::openClosed(0, 1), "", "the least squares' forgetting factor per cycle")          \
  F(double, stiffness_max, 1e5, Range::above(0), "N/m", "the estimate's largest stiffness")                           \
  F(double, damping_max, 200.0, Range::atLeast(0), "N s/m", "the estimate's largest damping")                         \
  F(double, excitation, 0.01, Range::atLeast(0), "m/s",                                                               \
    "the estimate learns while the TCP moves along the axis faster than this, and is held otherwise")                 \
  F(int, settle, 10, Range::atLeast(1), "", "updates of a new contact's estimate before it may be trusted")           \
  F(double, trust, 0.2, Range::above(0), "", "the estimate is trusted while its standard error is within this share") \
  F(double, stiffness_prior, 0.0, Range::atLeast(0), "N/m",                                                           \
    "the stiffness the MPIC predicts with from a contact's start until its estimate is trusted (0: none)")
  MPIC_FIELDS(ContactParameters, MPIC_CONTACT_FIELDS)
  static constexpr const char* kDoc = "The contact's spring and damper in the MPIC's prediction of the force.";
  void validate(const std::string& prefix = "") const;
};

/// What the estimate is this cycle, per axis.
struct ContactInfo {
  Eigen::Vector3d stiffness = Eigen::Vector3d::Zero();  //!< K_e given to the MPIC (0: none) [N/m]
  Eigen::Vector3d damping = Eigen::Vector3d::Zero();    //!< D_e given to the MPIC [N s/m]
  Eigen::Vector3i samples = Eigen::Vector3i::Zero();    //!< updates since the contact began (0: no contact)
  Eigen::Vector3d estimate = Eigen::Vector3d::Zero();   //!< the least squares' stiffness now, trusted or not [N/m]
};

class ContactEstimator {
 public:
  ContactEstimator() = default;
  /// `period`: the control period [s]; `force_cutoff`: the low-pass the measured force passed (0: none) [Hz]. Throws
  /// MpicError naming the field.
  ContactEstimator(const ContactParameters& params, double period, double force_cutoff);
  void reset();
  /// One cycle: the TCP's position and velocity and the measured external force on it (base frame) → the
  /// environment model (zero out of contact). Allocation-free; a sample that is not finite changes nothing.
  void update(const Eigen::Vector3d& p_tcp, const Eigen::Vector3d& v_tcp, const Eigen::Vector3d& f_ext,
              EnvironmentModel& environment);
  const ContactInfo& info() const { return info_; }

 private:
  struct Axis {
    bool contact = false;
    double p0 = 0.0;
    Eigen::Vector3d theta = Eigen::Vector3d::Zero();  // K_e, D_e, c
    Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
    int samples = 0;
    double noise = 0.0;       // the residuals' variance, forgetting as P [N²]
    double k = 0.0, d = 0.0;  // what the MPIC gets: the last trusted estimate (the prior before the first)
  };
  void start(Axis& a, double p, double f) const;
  void learn(Axis& a, double p, double v, double f) const;

  ContactParameters params_;
  double alpha_ = 1.0;     // the low-pass' step share (1: none)
  bool filtered_ = false;  // the low-pass has a sample
  Eigen::Vector3d p_f_ = Eigen::Vector3d::Zero(), v_f_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d P0_ = Eigen::Matrix3d::Zero();
  std::array<Axis, 3> axes_{};
  ContactInfo info_;
};

}  // namespace mpic
