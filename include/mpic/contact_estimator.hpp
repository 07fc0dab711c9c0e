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
/// held), projected onto [0, stiffness_max] × [0, damping_max] (a push that the arm yields to reads as a negative
/// stiffness: no spring, 0). Handed to the MPIC after `settle` updates; below release_force the contact is lost and
/// the estimate reset: the MPIC's prediction is then exactly the constant-force one.
struct ContactParameters {
#define MPIC_CONTACT_FIELDS(F)                                                                                     \
  F(bool, enabled, true, Range{}, "", "estimate the contact's stiffness and damping and give them to the MPIC")   \
  F(double, contact_force, 5.0, Range::above(0), "N", "an axis is in contact from this force along it on")        \
  F(double, release_force, 2.0, Range::atLeast(0), "N", "... and out of contact below this (the estimate reset)") \
  F(double, forgetting, 0.98, Range::openClosed(0, 1), "", "the least squares' forgetting factor per cycle")       \
  F(double, stiffness_max, 1e5, Range::above(0), "N/m", "the estimate's largest stiffness")                      \
  F(double, damping_max, 1e3, Range::atLeast(0), "N s/m", "the estimate's largest damping")                       \
  F(double, excitation, 0.002, Range::atLeast(0), "m/s",                                                         \
    "the estimate learns while the TCP moves along the axis faster than this, and is held otherwise")             \
  F(int, settle, 5, Range::atLeast(1), "", "updates of a new contact's estimate before the MPIC gets it")
  MPIC_FIELDS(ContactParameters, MPIC_CONTACT_FIELDS)
  static constexpr const char* kDoc = "The contact's spring and damper in the MPIC's prediction of the force.";
  void validate(const std::string& prefix = "") const;
};

/// What the estimate is this cycle, per axis.
struct ContactInfo {
  Eigen::Vector3d stiffness = Eigen::Vector3d::Zero();  //!< K_e given to the MPIC (0: none) [N/m]
  Eigen::Vector3d damping = Eigen::Vector3d::Zero();    //!< D_e given to the MPIC [N s/m]
  Eigen::Vector3i samples = Eigen::Vector3i::Zero();    //!< updates since the contact began (0: no contact)
};

class ContactEstimator {
 public:
  ContactEstimator() = default;
  /// `period`: the control period [s]. Throws MpicError naming the field.
  ContactEstimator(const ContactParameters& params, double period);
  bool enabled() const { return params_.enabled; }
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
  };
  void start(Axis& a, double p, double f) const;
  void learn(Axis& a, double p, double v, double f) const;

  ContactParameters params_;
  Eigen::Matrix3d P0_ = Eigen::Matrix3d::Zero();
  std::array<Axis, 3> axes_{};
  ContactInfo info_;
};

}  // namespace mpic
