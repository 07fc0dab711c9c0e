#include "mpic/limit_composer.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "mpic/errors.hpp"

namespace mpic {

using detail::fail;

namespace {
constexpr double kFarOffset = 1e3;  // a configured level far from any arm, for rows set every cycle [m, m/s]
}  // namespace

LimitComposer::LimitComposer(const ControllerParameters& params, RobotModel& model)
    : model_(&model),
      period_(params.period),
      Np_(params.mpic.Np),
      user_(params.mpic.constraints),
      safety_(params.safety),
      pfl_(params.pfl),
      ssm_(params.ssm) {
  const SafetyParameters& sp = params.safety;
  // The MPIC's constraints: the user's, and the reach sphere of the model as an inscribed polytope.
  ConstraintParameters constraints = params.mpic.constraints;
  const NormPolytope poly(constraints.norm_facets);  // the reach sphere's, the keep-outs' and the speed rows' facets
  if (sp.reach_margin >= 0.0) {
    Eigen::Vector3d center;
    double radius = 0.0;
    model.reachSphere(center, radius);
    const double r = radius - sp.reach_margin;
    if (!(r > 0.0))
      fail("safety.reach_margin", sp.reach_margin,
           "must be below the arm's reach " + detail::formatNumber(radius) + " m (< 0: off)");
    for (const auto& n : poly.normals) constraints.halfspaces.push_back({n, n.dot(center) + r * poly.offset});
  }
  // Rows whose values are set every cycle: the PFL speed along its direction, one keep-out per tracked point.
  if (params.pfl.enabled && params.pfl.direction.norm() > 0.0)
    constraints.velocity_halfspaces.push_back({params.pfl.direction.normalized(), kFarOffset});
  for (int j = 0; j < params.ssm.points; ++j)
    for (const auto& n : poly.normals) constraints.halfspaces.push_back({-n, kFarOffset});
  constraints_ = constraints;
  current_ = constraints;
  polytope_offset_ = poly.offset;
  polytope_normals_ = poly.normals;
  keep_out_facet_.assign(params.ssm.points, 0);
  user_halfspaces_ = static_cast<int>(params.mpic.constraints.halfspaces.size());
  user_velocity_halfspaces_ = static_cast<int>(params.mpic.constraints.velocity_halfspaces.size());
  humans_.setConstant(3, params.ssm.points, kInf);
  human_v_.setZero(3, params.ssm.points);
}

unsigned LimitComposer::userValues(const ControllerReference& ref, ConstraintValues& v) const {
  unsigned flags = 0;
  const int Np = Np_;
  const ConstraintParameters& user = user_;
  // Empty fields take the configured values, rejected ones keep the last.
  const auto levels = [&](const Eigen::Matrix3Xd& in, const Eigen::Vector3d& conf, Eigen::Matrix3Xd& to, bool upper) {
    const int shape = detail::constraintFieldShape(in, 3, Np, upper);
    if (shape < 0) flags |= kInputLimits;
    if (shape == 0) to.colwise() = conf;
    if (shape == 1)
      for (int k = 0; k < Np; ++k) to.col(k) = in.col(std::min<Eigen::Index>(k, in.cols() - 1));
  };
  levels(ref.limits.position_lower, user.position_lower, v.position_lower, false);
  levels(ref.limits.position_upper, user.position_upper, v.position_upper, true);
  levels(ref.limits.velocity_lower, user.velocity_lower, v.velocity_lower, false);
  levels(ref.limits.velocity_upper, user.velocity_upper, v.velocity_upper, true);
  const auto half = [&](const Eigen::Matrix3Xd& n_in, const Eigen::MatrixXd& d_in, const std::vector<HalfSpace>& conf,
                        Eigen::Matrix3Xd& n_to, Eigen::MatrixXd& d_to) {
    const int count = static_cast<int>(conf.size());
    const int sn = detail::normalsShape(n_in, count), so = detail::constraintFieldShape(d_in, count, Np, true);
    if (sn < 0 || so < 0) flags |= kInputLimits;
    for (int h = 0; h < count; ++h) {
      if (sn >= 0) n_to.col(h) = sn == 0 ? conf[h].n : Eigen::Vector3d(n_in.col(h));
      for (int k = 0; k < Np && so >= 0; ++k)
        d_to(h, k) = so == 0 ? conf[h].d : d_in(h, std::min<Eigen::Index>(k, d_in.cols() - 1));
    }
  };
  half(ref.limits.halfspace_normals, ref.limits.halfspace_offsets, user.halfspaces, v.halfspace_normals,
       v.halfspace_offsets);
  half(ref.limits.velocity_halfspace_normals, ref.limits.velocity_halfspace_offsets, user.velocity_halfspaces,
       v.velocity_halfspace_normals, v.velocity_halfspace_offsets);
  return flags;
}

void LimitComposer::pfl(const ArmState& arm, const Eigen::Vector3d& v_tcp, double& limit, ConstraintValues& v,
                        ControllerOutput& out) {
  out.pfl_speed_limit = kInf;
  out.effective_mass = 0.0;
  if (!pfl_.enabled) return;
  const SafetyParameters& sp = safety_;
  // m_R(u) = 1 / (uᵀ J_v M⁻¹ J_vᵀ u): the arm's mass felt at the TCP along u.
  const Eigen::LLT<MatrixJ> llt(model_->massMatrix(arm.q));
  const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::ColMajor, kMaxJoints, 3> X =
      llt.solve(arm.J.topRows<3>().transpose());
  const Eigen::Matrix3d Lambda_inv = arm.J.topRows<3>() * X;
  const bool every = !(pfl_.direction.norm() > 0.0);
  const Eigen::Vector3d u = every ? Eigen::Vector3d::UnitX() : Eigen::Vector3d(pfl_.direction.normalized());
  const double inv = every ? Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(Lambda_inv).eigenvalues().minCoeff()
                           : u.dot(Lambda_inv * u);
  const double m_R = inv > 0.0 && std::isfinite(inv) ? 1.0 / inv : kInf;
  const double v_pfl = pflSpeedLimit(pfl_.limits(), m_R);
  out.pfl_speed_limit = v_pfl;
  out.effective_mass = m_R;
  if (every) {
    limit = std::min(limit, v_pfl);
    return;
  }
  // The speed along u, with the arm's own speed along u fed back as for the speed limit. The command's speed along
  // u may fall to the target no faster than braking along −v_c at the acceleration limit lowers it (as the MPIC
  // does for its speed rows), so the rows stay feasible.
  const double over = u.dot(v_tcp) - sp.speed_feedback_threshold * v_pfl;
  const double lowered = v_pfl - sp.speed_feedback * over;
  const double target = over > 0.0 && lowered >= 0.0 ? lowered : v_pfl;
  const Eigen::Vector3d& v_c = arm.command.v;
  const double a_brake = constraints_.acceleration_limit * polytope_offset_;
  const double along = u.dot(v_c), vn = v_c.norm();
  const int row = user_velocity_halfspaces_;
  for (int k = 0; k < Np_; ++k) {
    const double lambda =
        vn > 0.0 && std::isfinite(a_brake) ? std::max(0.0, 1.0 - (k + 1) * period_ * a_brake / vn) : 0.0;
    v.velocity_halfspace_offsets(row, k) = std::max(target, lambda * along);
  }
}

unsigned LimitComposer::ssm(const ControllerReference& ref, const ArmState& arm, double& limit, ConstraintValues& v,
                            ControllerOutput& out) {
  out.ssm_speed_limit = kInf;
  out.separation = kInf;
  const SsmParameters& ssm = ssm_;
  if (ssm.points <= 0) return 0;
  unsigned flags = 0;
  const auto sane = [](const Eigen::Matrix3Xd& m) {
    return !m.hasNaN() && (m.array().abs() <= detail::kInputSanityLimit || m.array().isInf()).all();
  };
  if (ref.human_points.cols() == ssm.points && sane(ref.human_points))
    humans_ = ref.human_points;
  else
    flags |= kInputHumans;
  const bool moving = ref.human_velocities.cols() == ssm.points;
  if (moving && ref.human_velocities.allFinite() &&
      ref.human_velocities.cwiseAbs().maxCoeff() <= detail::kInputSanityLimit)
    human_v_ = ref.human_velocities;
  else if (ref.human_velocities.cols() != 0)
    flags |= kInputHumans;
  const double a = ssm.stop_deceleration > 0.0 ? ssm.stop_deceleration : constraints_.acceleration_limit;
  const int facets = static_cast<int>(polytope_normals_.size());
  const int base = static_cast<int>(constraints_.halfspaces.size()) - ssm.points * facets;
  double v_ssm = kInf;
  for (int j = 0; j < ssm.points; ++j) {
    const Eigen::Vector3d h = humans_.col(j);
    if (!h.allFinite()) {  // nobody there: the keep-out is free
      v.halfspace_offsets.middleRows(base + j * facets, facets).setConstant(kInf);
      continue;
    }
    const Eigen::Vector3d d = arm.p_tcp - h;
    const double S = d.norm();
    out.separation = std::min(out.separation, S);
    const double v_h = moving ? std::max(0.0, human_v_.col(j).dot(d) / std::max(S, 1e-9)) : ssm.human_speed;
    v_ssm = std::min(v_ssm, ssm.speedLimit(S, v_h, a));
    // Keep-out: a plane tangent to the sphere around h, n·p_c >= n·h + r, with n the facet normal of the norm
    // polytope that separates the command from the person best (any unit n keeps the sphere out; at worst the
    // command keeps r / cos θ with θ the angle to the nearest facet). Each facet has its own row, all but the
    // chosen one free, so the QP's matrix never changes (a new normal would make the backend refactor).
    const Eigen::Vector3d e = arm.command.p - h;
    int& best = keep_out_facet_[j];
    for (int i = 0; i < facets; ++i)  // hysteresis: another facet must separate better by 1 mm
      if (polytope_normals_[i].dot(e) > polytope_normals_[best].dot(e) + 1e-3) best = i;
    for (int i = 0; i < facets; ++i)
      v.halfspace_offsets.row(base + j * facets + i)
          .setConstant(i == best ? -(polytope_normals_[i].dot(h) + ssm.keep_out) : kInf);
  }
  out.ssm_speed_limit = v_ssm;
  limit = std::min(limit, v_ssm);
  return flags;
}

double LimitComposer::followRate(const ConstraintValues& v) const {
  double follow = 0.0;  // [m/s]
  const auto rate = [&](double before, double now) {
    return std::isfinite(before) && std::isfinite(now) ? (now - before) / period_ : 0.0;
  };
  for (int k = 1; k < Np_; ++k) {
    for (int i = 0; i < 3; ++i) {
      follow = std::max(follow, -rate(v.position_upper(i, k - 1), v.position_upper(i, k)));
      follow = std::max(follow, rate(v.position_lower(i, k - 1), v.position_lower(i, k)));
    }
    for (int h = 0; h < user_halfspaces_; ++h)
      follow = std::max(
          follow, -rate(v.halfspace_offsets(h, k - 1), v.halfspace_offsets(h, k)) / v.halfspace_normals.col(h).norm());
  }
  return follow;
}

unsigned LimitComposer::compose(const ControllerReference& ref, const ArmState& arm, MpicInput& in,
                                ControllerOutput& out) {
  ConstraintValues& v = in.limits;
  unsigned flags = userValues(ref, v);
  // The speed limit of every source: configured, the caller's, PFL in every direction, SSM.
  const double configured = constraints_.speed_limit;
  double limit = configured;
  if (std::isnan(ref.speed_limit))
    flags |= kInputLimits;
  else
    limit = std::min(limit, std::max(ref.speed_limit, 0.0));
  const Eigen::Vector3d v_tcp = arm.J.topRows<3>() * arm.qd;  // the arm's TCP velocity
  pfl(arm, v_tcp, limit, v, out);
  flags |= ssm(ref, arm, limit, v, out);

  // Speed feedback on the limit of every source: the arm overshoots the commanded speed while it catches up a
  // tracking lag, so the command's limit is lowered in proportion to the measured TCP speed above a threshold under
  // it, and the arm, not only the command, keeps it (in steady state at v = v_max (1 + g θ) / (1 + g), 97.6 % with
  // the defaults). Only where slowing the command slows the arm: an arm so far over that the limit would drop
  // below zero is being pushed, not catching up (the command governor keeps the command at it), and keeps the
  // limit. Nor does the feedback lower it below what following a moving bound takes: the fastest inward rate in the
  // preview of the user's levels and half-spaces, over the polytope's offset (else the wall gains on a command the
  // feedback slowed, while a push makes the arm overshoot).
  const SafetyParameters& sp = safety_;
  const double follow = followRate(v);
  out.speed_limit = limit;
  const double over = v_tcp.norm() - sp.speed_feedback_threshold * limit;
  const double lowered = limit - sp.speed_feedback * over;
  const double applied =
      std::max(over > 0.0 && lowered >= 0.0 ? lowered : limit, std::min(limit, follow / polytope_offset_));
  in.speed_limit = applied < configured ? applied : kInf;
  v.applyTo(constraints_, Np_, &current_, 1);
  current_.speed_limit = std::min(configured, limit);
  return flags;
}

}  // namespace mpic
