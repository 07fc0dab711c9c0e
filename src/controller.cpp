#include "mpic/controller.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "mpic/errors.hpp"

namespace mpic {

using detail::fail;

// ---- parameters ----------------------------------------------------------------------------------------

void WrenchParameters::validate(const std::string& prefix) const {
  validateFields(*this, prefix);
}

void SafetyParameters::validate(const std::string& prefix) const {
  validateFields(*this, prefix);
}

BodyRegionLimits isoBodyRegionLimits(BodyRegion region) {
  // ISO/TS 15066:2016, Annex A: quasi-static force limits (Table A.2), doubled for transient contact (A.3.3), and the
  // effective spring constants [N/mm] and masses [kg] of Table A.3.
  struct Row {
    double quasi_static, k_n_per_mm, mass;
  };
  static constexpr Row kTable[] = {
      {130, 150, 4.4},  // skull and forehead
      {65, 75, 4.4},    // face
      {150, 50, 1.2},   // neck
      {210, 35, 40},    // back and shoulders
      {140, 25, 40},    // chest
      {110, 10, 40},    // abdomen
      {180, 25, 40},    // pelvis
      {150, 30, 3},     // upper arms and elbow joints
      {160, 40, 2},     // lower arms and wrist joints
      {140, 75, 0.6},   // hands and fingers
      {220, 50, 75},    // thighs and knees
      {130, 60, 75},    // lower legs
  };
  const Row& r = kTable[static_cast<int>(region)];
  return {2.0 * r.quasi_static, 1e3 * r.k_n_per_mm, r.mass};
}

double pflSpeedLimit(const BodyRegionLimits& body, double robot_mass) {
  const double inv_mu = 1.0 / body.mass + (robot_mass > 0.0 ? 1.0 / robot_mass : kInf);
  return body.transient_force * std::sqrt(inv_mu / body.stiffness);  // F / √(μ k)
}

BodyRegionLimits PflParameters::limits() const {
  BodyRegionLimits b = isoBodyRegionLimits(region);
  if (transient_force > 0.0) b.transient_force = transient_force;
  if (stiffness > 0.0) b.stiffness = stiffness;
  if (body_mass > 0.0) b.mass = body_mass;
  return b;
}

double SsmParameters::speedLimit(double separation, double v_h, double a) const {
  // S >= v_h (T_r + v_r / a) + v_r T_r + v_r² / (2 a) + C + Z: the largest root v_r of
  // v_r² / (2 a) + v_r (T_r + v_h / a) − (S − C − Z − v_h T_r) = 0.
  const double room = separation - intrusion - uncertainty - v_h * reaction_time;
  if (!(room > 0.0)) return 0.0;
  if (!std::isfinite(a)) {
    const double b = reaction_time;
    return b > 0.0 ? room / b : kInf;
  }
  const double b = reaction_time + v_h / a;
  return a * (std::sqrt(b * b + 2.0 * room / a) - b);
}

void ControllerParameters::validate(const std::string& prefix) const {
  using detail::join;
  validatePeriod(period, join(prefix, "period"));
  validateFields(*this, prefix);
  adrc.validatePeriod(period, join(prefix, "adrc"));
  if (period * safety.hold_damping >= 0.5)
    fail(join(prefix, "safety.hold_damping"), safety.hold_damping,
         "must be < 0.5 / period = " + detail::formatNumber(0.5 / period) +
             " (discrete damping 2 ωd period < 1) [rad/s]");
}

ControllerReference::ControllerReference(int Np)
    : p_d(Eigen::Matrix3Xd::Zero(3, Np)), v_d(Eigen::Matrix3Xd::Zero(3, Np)), a_d(Eigen::Matrix3Xd::Zero(3, Np)) {}

namespace {
constexpr double kFarOffset = 1e3;  // a configured level far from any arm, for rows set every cycle [m, m/s]
}  // namespace

void ControllerReference::holdReference(const Eigen::Vector3d& p, const Eigen::Vector3d& v, const Eigen::Vector3d& a) {
  p_d.colwise() = p;
  v_d.colwise() = v;
  a_d.colwise() = a;
}

// ---- controller ----------------------------------------------------------------------------------------

Controller::Controller() = default;
Controller::~Controller() = default;

Controller::Controller(const RobotModel& model, const ControllerParameters& params) {
  configure(model, params);
}

void Controller::configure(const RobotModel& model, const ControllerParameters& params) {
  params.validate();
  auto robot = std::make_unique<RobotModel>(model);
  const int n = robot->dof();
  VectorJ limit =
      params.torque_limit.size() != 0 ? detail::perJoint(params.torque_limit, n, "torque_limit") : robot->effortLimit();
  for (int i = 0; i < n; ++i)
    if (!(std::isfinite(limit[i]) && limit[i] > 0.0))
      fail("torque_limit[" + std::to_string(i) + "]", limit[i],
           "must be finite and > 0 [N m] (the URDF gives none for this joint: set torque_limit)");
  limit *= params.torque_limit_scale;
  const double period = params.period;
  const SafetyParameters& sp = params.safety;
  // The MPIC's constraints: the user's, and the reach sphere of the model as an inscribed polytope.
  ConstraintParameters constraints = params.mpic.constraints;
  const NormPolytope poly(constraints.norm_facets);  // the reach sphere's, the keep-outs' and the speed rows' facets
  if (sp.reach_margin >= 0.0) {
    Eigen::Vector3d center;
    double radius = 0.0;
    robot->reachSphere(center, radius);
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
  MpicParameters mpic_params = params.mpic;
  mpic_params.constraints = constraints;
  std::unique_ptr<Mpic> mpic;
  std::unique_ptr<ImpedanceController> ic;
  if (params.cartesian_law == CartesianLaw::Mpic)
    mpic = std::make_unique<Mpic>(mpic_params, period);
  else
    ic = std::make_unique<ImpedanceController>(params.mpic.impedance, period);
  auto joint_map = std::make_unique<JointMap>(*robot, params.joint_map, period);
  const VectorJ q_lo = robot->positionLower(), q_hi = robot->positionUpper();
  VectorJ qd_max = robot->velocityLimit();
  for (int i = 0; i < n; ++i)
    if (!(std::isfinite(qd_max[i]) && qd_max[i] > 0.0)) qd_max[i] = kInf;
  {
    VectorJ lo = q_lo.array() + sp.joint_position_margin, hi = q_hi.array() - sp.joint_position_margin;
    for (int i = 0; i < n; ++i)
      if (lo[i] > hi[i]) lo[i] = hi[i] = 0.5 * (q_lo[i] + q_hi[i]);
    joint_map->setLimits(lo, hi, sp.joint_velocity_scale * qd_max);
  }
  std::unique_ptr<Adrc> adrc;
  std::unique_ptr<ComputedTorque> ct;
  if (params.joint_tracker == JointTrackerType::Adrc)
    adrc = std::make_unique<Adrc>(*robot, params.adrc, period, limit);
  else
    ct = std::make_unique<ComputedTorque>(*robot, params.computed_torque, period, limit);
  // Nothing above threw: commit.
  params_ = params;
  constraints_ = constraints;
  current_ = constraints;
  polytope_offset_ = poly.offset;
  polytope_normals_ = poly.normals;
  keep_out_facet_.assign(params.ssm.points, 0);
  user_halfspaces_ = static_cast<int>(params.mpic.constraints.halfspaces.size());
  user_velocity_halfspaces_ = static_cast<int>(params.mpic.constraints.velocity_halfspaces.size());
  humans_.setConstant(3, params.ssm.points, kInf);
  human_v_.setZero(3, params.ssm.points);
  q_lower_ = q_lo;
  q_upper_ = q_hi;
  qd_max_ = qd_max;
  fault_cycles_ = std::max(1, static_cast<int>(std::ceil(sp.fault_time / period - 1e-9)));
  limit_ = limit;
  adrc_ = std::move(adrc);
  ct_ = std::move(ct);
  joint_map_ = std::move(joint_map);
  mpic_ = std::move(mpic);
  ic_ = std::move(ic);
  model_ = std::move(robot);
  mpic_in_ = MpicInput(params_.mpic.Np);
  mpic_in_.limits.assign(constraints_, params_.mpic.Np);
  mpic_out_ = MpicOutput(params_.mpic.Np);
  reset_ = false;
}

void Controller::setImpedance(const ImpedanceParameters& impedance, const Eigen::Matrix3d& R, double ramp_time) {
  if (!configured()) fail("controller", "not configured", "call configure(model, parameters) first");
  if (mpic_) mpic_->setImpedance(impedance, R, ramp_time);
  if (ic_) ic_->setImpedance(impedance);
}

unsigned Controller::prepareLimits(const ControllerReference& ref, const Matrix6J& J, ControllerOutput& out) {
  unsigned flags = 0;
  const int Np = params_.mpic.Np;
  const ConstraintParameters& user = params_.mpic.constraints;
  ConstraintValues& v = mpic_in_.limits;
  // The user's rows: empty fields take the configured values, rejected ones keep the last.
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

  // The speed limit of every source: configured, the caller's, PFL in every direction, SSM.
  const double configured = constraints_.speed_limit;
  double limit = configured;
  if (std::isnan(ref.speed_limit))
    flags |= kInputLimits;
  else
    limit = std::min(limit, std::max(ref.speed_limit, 0.0));
  const Eigen::Vector3d v_tcp = J.topRows<3>() * last_qd_;
  const SafetyParameters& sp = params_.safety;
  // The command's speed along u may fall to `target` no faster than braking along −v_c at the acceleration limit
  // lowers it (as the MPIC does for its speed rows), so the rows stay feasible.
  const Eigen::Vector3d& v_c = last_command_.v;
  const double a_brake = constraints_.acceleration_limit * polytope_offset_;
  const auto reachable = [&](int k, double along, double target) {
    const double vn = v_c.norm();
    const double lambda = vn > 0.0 && std::isfinite(a_brake) ? std::max(0.0, 1.0 - k * period() * a_brake / vn) : 0.0;
    return std::max(target, lambda * along);
  };

  out.pfl_speed_limit = kInf;
  out.effective_mass = 0.0;
  const PflParameters& pfl = params_.pfl;
  if (pfl.enabled) {
    // m_R(u) = 1 / (uᵀ J_v M⁻¹ J_vᵀ u): the arm's mass felt at the TCP along u.
    const Eigen::LLT<MatrixJ> llt(model_->massMatrix(last_q_));
    const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::ColMajor, kMaxJoints, 3> X =
        llt.solve(J.topRows<3>().transpose());
    const Eigen::Matrix3d Lambda_inv = J.topRows<3>() * X;
    const bool every = !(pfl.direction.norm() > 0.0);
    const Eigen::Vector3d u = every ? Eigen::Vector3d::UnitX() : Eigen::Vector3d(pfl.direction.normalized());
    const double inv = every ? Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(Lambda_inv).eigenvalues().minCoeff()
                             : u.dot(Lambda_inv * u);
    const double m_R = inv > 0.0 && std::isfinite(inv) ? 1.0 / inv : kInf;
    const double v_pfl = pflSpeedLimit(pfl.limits(), m_R);
    out.pfl_speed_limit = v_pfl;
    out.effective_mass = m_R;
    if (every) {
      limit = std::min(limit, v_pfl);
    } else {
      // The speed along u, with the arm's own speed along u fed back as for the speed limit.
      const double over = u.dot(v_tcp) - sp.speed_feedback_threshold * v_pfl;
      const double lowered = v_pfl - sp.speed_feedback * over;
      const double target = over > 0.0 && lowered >= 0.0 ? lowered : v_pfl;
      const int row = user_velocity_halfspaces_;
      for (int k = 0; k < Np; ++k) v.velocity_halfspace_offsets(row, k) = reachable(k + 1, u.dot(v_c), target);
    }
  }

  out.ssm_speed_limit = kInf;
  out.separation = kInf;
  const SsmParameters& ssm = params_.ssm;
  if (ssm.points > 0) {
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
    const int base =
        static_cast<int>(constraints_.halfspaces.size()) - ssm.points * static_cast<int>(polytope_normals_.size());
    double v_ssm = kInf;
    for (int j = 0; j < ssm.points; ++j) {
      const Eigen::Vector3d h = humans_.col(j);
      if (!h.allFinite()) {  // nobody there: the keep-out is free
        const int facets = static_cast<int>(polytope_normals_.size());
        v.halfspace_offsets.middleRows(base + j * facets, facets).setConstant(kInf);
        continue;
      }
      const Eigen::Vector3d d = p_meas_ - h;
      const double S = d.norm();
      out.separation = std::min(out.separation, S);
      const double v_h = moving ? std::max(0.0, human_v_.col(j).dot(d) / std::max(S, 1e-9)) : ssm.human_speed;
      v_ssm = std::min(v_ssm, ssm.speedLimit(S, v_h, a));
      // Keep-out: a plane tangent to the sphere around h, n·p_c >= n·h + r, with n the facet normal of the norm
      // polytope that separates the command from the person best (any unit n keeps the sphere out; at worst the
      // command keeps r / cos θ with θ the angle to the nearest facet). Each facet has its own row, all but the
      // chosen one free, so the QP's matrix never changes (a new normal would make the backend refactor).
      const Eigen::Vector3d e = last_command_.p - h;
      const int facets = static_cast<int>(polytope_normals_.size());
      int& best = keep_out_facet_[j];
      for (int i = 0; i < facets; ++i)  // hysteresis: another facet must separate better by 1 mm
        if (polytope_normals_[i].dot(e) > polytope_normals_[best].dot(e) + 1e-3) best = i;
      for (int i = 0; i < facets; ++i)
        v.halfspace_offsets.row(base + j * facets + i)
            .setConstant(i == best ? -(polytope_normals_[i].dot(h) + ssm.keep_out) : kInf);
    }
    out.ssm_speed_limit = v_ssm;
    limit = std::min(limit, v_ssm);
  }

  // Speed feedback on the limit of every source: the arm overshoots the commanded speed while it catches up a
  // tracking lag, so the command's limit is lowered in proportion to the measured TCP speed above a threshold under
  // it, and the arm, not only the command, keeps it (in steady state at v = v_max (1 + g θ) / (1 + g), 97.6 % with
  // the defaults). Only where slowing the command slows the arm: an arm so far over that the limit would drop
  // below zero is being pushed, not catching up (pullLead keeps the command at it), and keeps the limit.
  // Nor does the feedback lower it below what following a moving bound takes: the fastest inward rate in the
  // preview of the user's levels and half-spaces, over the polytope's offset (else the wall gains on a command the
  // feedback slowed, while a push makes the arm overshoot).
  double follow = 0.0;  // [m/s]
  for (int k = 1; k < Np; ++k) {
    const auto rate = [&](double before, double now) {
      return std::isfinite(before) && std::isfinite(now) ? (now - before) / period() : 0.0;
    };
    for (int i = 0; i < 3; ++i) {
      follow = std::max(follow, -rate(v.position_upper(i, k - 1), v.position_upper(i, k)));
      follow = std::max(follow, rate(v.position_lower(i, k - 1), v.position_lower(i, k)));
    }
    for (int h = 0; h < user_halfspaces_; ++h)
      follow = std::max(
          follow, -rate(v.halfspace_offsets(h, k - 1), v.halfspace_offsets(h, k)) / v.halfspace_normals.col(h).norm());
  }
  out.speed_limit = limit;
  const double over = v_tcp.norm() - sp.speed_feedback_threshold * limit;
  const double lowered = limit - sp.speed_feedback * over;
  const double applied =
      std::max(over > 0.0 && lowered >= 0.0 ? lowered : limit, std::min(limit, follow / polytope_offset_));
  mpic_in_.speed_limit = applied < configured ? applied : kInf;
  v.applyTo(constraints_, Np, &current_, 1);
  current_.speed_limit = std::min(configured, limit);
  return flags;
}

ControllerReference Controller::makeReference() const {
  ControllerReference ref(params_.mpic.Np);
  ref.human_points.setConstant(3, params_.ssm.points, kInf);
  ref.holdReference(p_reset_, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  ref.R_d = R_reset_;
  return ref;
}

void Controller::resetCommon(double t, const VectorJ& q, const VectorJ& qd) {
  if (!configured()) fail("controller", "not configured", "call configure(model, parameters) before reset");
  if (!std::isfinite(t)) fail("t", t, "must be finite [s]");
  const int n = model_->dof();
  if (q.size() != n)
    fail("q", std::to_string(q.size()) + " values", "must have one per joint (" + std::to_string(n) + ")");
  if (qd.size() != n)
    fail("qd", std::to_string(qd.size()) + " values", "must have one per joint (" + std::to_string(n) + ")");
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(q[i])) fail("q[" + std::to_string(i) + "]", q[i], "must be finite [rad]");
    if (!std::isfinite(qd[i])) fail("qd[" + std::to_string(i) + "]", qd[i], "must be finite [rad/s]");
  }
  Matrix6J J;
  model_->kinematics(q, p_meas_, R_meas_, J);
  const Eigen::Vector3d v0 = J.topRows<3>() * qd;
  reset_excess_ = constraints_.excess(p_meas_, v0);
  last_command_ = CartesianCommand{p_meas_, v0, Eigen::Vector3d::Zero()};
  if (mpic_) mpic_->reset(p_meas_, v0);
  if (ic_) ic_->reset(p_meas_, v0);
  joint_map_->reset(q);
  if (ct_) ct_->reset(q, qd);
  mpic_in_.holdReference(p_meas_, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  p_reset_ = p_meas_;
  R_reset_ = R_meas_;
  last_q_ = q;
  last_qd_ = qd;
  pred_qd_ = qd;
  push_tau_.setZero(n);
  hold_offset_.setZero();
  hold_rate_.setZero();
  raw_q_ = q;
  raw_qd_ = qd;
  raw_wrench_.setConstant(std::numeric_limits<double>::quiet_NaN());
  stale_q_ = stale_qd_ = stale_w_ = 0;
  live_cycles_ = hold_saturated_ = 0;
  hold_passive_ = passive_only_ = false;
  fault_ = FaultReason::None;
  last_wrench_.setZero();
  last_R_d_ = R_meas_;
  last_w_d_.setZero();
  filt_f_.setZero();
  filt_m_.setZero();
  filter_started_ = false;
  last_t_ = t;
  raw_t_ = t;
  reset_ = true;
}

void Controller::reset(double t, const VectorJ& q, const VectorJ& qd) {
  resetCommon(t, q, qd);
  if (adrc_) adrc_->reset(q, qd);
  last_tau_ = model_->gravity(q);
}

void Controller::reset(double t, const VectorJ& q, const VectorJ& qd, const VectorJ& tau_applied) {
  if (configured() && tau_applied.size() != model_->dof())
    fail("tau_applied", std::to_string(tau_applied.size()) + " values",
         "must have one per joint (" + std::to_string(model_->dof()) + ")");
  for (Eigen::Index i = 0; i < tau_applied.size(); ++i)
    if (!std::isfinite(tau_applied[i]))
      fail("tau_applied[" + std::to_string(i) + "]", tau_applied[i], "must be finite [N m]");
  resetCommon(t, q, qd);
  if (adrc_) adrc_->reset(q, qd, tau_applied);
  last_tau_ = tau_applied;
}

void Controller::processWrench(const Vector6d& raw, ControllerOutput& out) {
  const WrenchParameters& w = params_.wrench;
  Eigen::Vector3d f, m;
  if (w.sensor_frame) {
    // Sensor axes in the base frame; the sensor sits at the flange, the TCP at the model's tool offset.
    const Eigen::Matrix3d R_s = R_meas_ * model_->toolOffsetRotation().transpose();
    const Eigen::Vector3d weight = R_s.transpose() * (w.tool_mass * w.gravity);  // tool weight, sensor axes
    const Eigen::Vector3d F = raw.head<3>() - w.bias.head<3>() - weight;
    const Eigen::Vector3d Ms = raw.tail<3>() - w.bias.tail<3>() - w.tool_com.cross(weight);
    f = R_s * F;
    m = R_s * (Ms - model_->toolOffsetPosition().cross(F));  // moment about the TCP
  } else {
    f = raw.head<3>() - w.bias.head<3>();
    m = raw.tail<3>() - w.bias.tail<3>();
  }
  if (w.cutoff_frequency > 0.0 && filter_started_) {
    const double alpha = 1.0 - std::exp(-2.0 * M_PI * w.cutoff_frequency * period());
    filt_f_ += alpha * (f - filt_f_);
    filt_m_ += alpha * (m - filt_m_);
  } else {
    filt_f_ = f;
    filt_m_ = m;
    filter_started_ = true;
  }
  out.f_ext = filt_f_;
  out.m_ext = filt_m_;
}

namespace {
void clampNorm(Eigen::Vector3d& v, double limit) {
  if (v.norm() > limit) v *= limit / v.norm();
}
}  // namespace

void Controller::clampToBounds(CartesianCommand& c) const {
  const ConstraintParameters& b = current_;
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
  clampNorm(c.v, b.speed_limit);
}

unsigned Controller::validateJoints(const VectorJ& q, const VectorJ& qd) {
  const SafetyParameters& sp = params_.safety;
  const double Ts = period();
  unsigned flags = 0;
  bool q_ok = q.allFinite();
  // The velocity the prediction moves with: none while the readings are accepted (the sample is compared with
  // the last one), else the live q̇ if it is trusted, else the model's dead reckoning.
  const int n = model_->dof();
  VectorJ qd_pred = VectorJ::Zero(n);
  if (stale_q_ > 0) qd_pred = qd.allFinite() && stale_qd_ == 0 ? last_qd_ : pred_qd_;
  for (int i = 0; i < n && q_ok; ++i) {
    q_ok = q[i] >= q_lower_[i] - sp.joint_input_margin && q[i] <= q_upper_[i] + sp.joint_input_margin;
    // A step from the prediction (the last accepted q, or, while samples are rejected, q integrated from the
    // trusted q̇ or the model's) that the velocity limit cannot explain. The allowance does not grow while
    // samples are rejected: an offset that lasts is a fault, not a new position. Once faulted, a reading within
    // joint_resync_error of the prediction is taken again (the prediction drifts while it is blind); one that
    // stays offset further is never believed (the hold stays passive, gravity at the prediction).
    const double allowance = faulted() && stale_q_ > 0
                                 ? std::max(sp.joint_resync_error, sp.joint_jump_factor * Ts * qd_max_[i])
                                 : sp.joint_jump_factor * Ts * qd_max_[i];
    q_ok = q_ok && std::abs(q[i] - (last_q_[i] + Ts * qd_pred[i])) <= allowance;
  }
  bool qd_ok = qd.allFinite();
  // Once faulted, an over-speed arm is what the hold's damping must act on: a finite live q̇ is taken as it is.
  for (int i = 0; i < n && qd_ok; ++i) qd_ok = faulted() || std::abs(qd[i]) <= sp.joint_velocity_factor * qd_max_[i];
  // A frozen sensor repeats itself to the bit, velocity included (an all-zero q̇ is an idealised caller at rest).
  if (q == raw_q_ && qd == raw_qd_ && qd.cwiseAbs().maxCoeff() > 0.0) {
    flags |= kInputFrozen;
    q_ok = qd_ok = false;  // a frozen q̇ is as stale as q: it must not drive the damping of a hold
  }
  raw_q_ = q;
  raw_qd_ = qd;
  if (qd_ok) {
    last_qd_ = qd;
    pred_qd_ = qd;
    stale_qd_ = 0;
  } else {
    flags |= kInputVelocity;
    ++stale_qd_;
    // Dead reckoning for the hold's damping: the model driven by the torque applied last cycle and the push of
    // the last trusted wrench (none when it is not). Bounded by the velocity check's own limit.
    pred_qd_ += Ts * model_->forwardDynamics(last_q_, pred_qd_, last_tau_ + push_tau_);
    pred_qd_ = pred_qd_.cwiseMax(-sp.joint_velocity_factor * qd_max_).cwiseMin(sp.joint_velocity_factor * qd_max_);
    if (!pred_qd_.allFinite()) pred_qd_.setZero();
  }
  if (q_ok) {
    last_q_ = q;
    stale_q_ = 0;
  } else {
    flags |= kInputPosition;
    ++stale_q_;
    // The prediction stands in for the rejected sample: integrated from this cycle's q̇ if it was accepted,
    // else from the model's.
    last_q_ += Ts * (qd_ok ? last_qd_ : pred_qd_);
  }
  return flags;
}

unsigned Controller::validateWrench(const Vector6d& wrench) {
  const WrenchParameters& w = params_.wrench;
  // The slew allowance does not grow while samples are rejected: a glitch that lasts is a fault, not a new level.
  const double Ts = period();
  // A stuck sensor repeats itself to the bit (an all-zero wrench is a missing sensor, not a stuck one).
  const bool stuck = wrench == raw_wrench_ && !wrench.isZero(0.0);
  bool ok = wrench.allFinite() && !stuck;
  for (int i = 0; i < 3 && ok; ++i)
    ok = std::abs(wrench[i]) <= w.force_limit && std::abs(wrench[3 + i]) <= w.moment_limit &&
         std::abs(wrench[i] - last_wrench_[i]) <= w.force_slew_rate * Ts &&
         std::abs(wrench[3 + i] - last_wrench_[3 + i]) <= w.moment_slew_rate * Ts;
  raw_wrench_ = wrench;
  if (ok) {
    last_wrench_ = wrench;
    stale_w_ = 0;
    return 0;
  }
  ++stale_w_;
  return kInputWrench;
}

double Controller::reachableFraction(const Eigen::Vector3d& from, const Eigen::Vector3d& to) const {
  // A convex set: bisection along the segment.
  const double e0 = std::max(current_.positionExcess(from), 0.0) + 1e-12;
  if (current_.positionExcess(to) <= e0) return 1.0;
  const Eigen::Vector3d d = to - from;
  double lo = 0.0, hi = 1.0;
  for (int it = 0; it < 40; ++it) {
    const double mid = 0.5 * (lo + hi);
    (current_.positionExcess(from + mid * d) <= e0 ? lo : hi) = mid;
  }
  return lo;
}

void Controller::pullCommand(CartesianCommand& current, const Eigen::Vector3d& p, const Eigen::Vector3d& v) {
  const double t = reachableFraction(current.p, p);
  const Eigen::Vector3d pn = current.p + t * (p - current.p);
  Eigen::Vector3d vn = t * v + (1.0 - t) * current.v;
  clampNorm(vn, constraints_.speed_limit);
  if (!(pn.allFinite() && vn.allFinite())) return;
  current.p = pn;
  current.v = vn;
  if (mpic_) mpic_->correct(pn, vn);
  if (ic_) ic_->correct(pn, vn);
}

void Controller::yieldHold(CartesianCommand& c, const Eigen::Vector3d& f_ext) {
  // The offset follows f/K with a first-order lag of kYieldTime, its rate within what the command's own speed
  // leaves under the speed limit and changing no faster than the acceleration limit: a smooth command, so the
  // tracker's feed-forward does not kick.
  constexpr double kYieldTime = 0.3;  // [s]
  const double K = params_.safety.hold_yield_stiffness, Ts = period();
  const bool trusted = fault_ != FaultReason::Wrench && stale_w_ == 0 && std::isfinite(K);
  const Eigen::Vector3d target = trusted ? Eigen::Vector3d(f_ext / K) : Eigen::Vector3d::Zero();
  Eigen::Vector3d rate = (target - hold_offset_) / kYieldTime;
  const double room = constraints_.speed_limit - c.v.norm();
  clampNorm(rate, std::max(room, 0.0));
  Eigen::Vector3d change = rate - hold_rate_;
  clampNorm(change, constraints_.acceleration_limit * Ts);
  Eigen::Vector3d next = hold_rate_ + change;
  if (!next.allFinite()) next.setZero();
  // As far as the bounds allow the braked command itself (its excess never grows): stopped where they stop it.
  const Eigen::Vector3d wanted = hold_offset_ + Ts * next;
  const double t = reachableFraction(c.p, c.p + wanted);
  hold_rate_ = t < 1.0 ? Eigen::Vector3d::Zero() : next;
  hold_offset_ = t * wanted;
  c.p += hold_offset_;
  c.v += hold_rate_;
}

void Controller::pullLead(CartesianCommand& command) {
  // A command that leads the arm by more than the arm follows (a push that overpowers it) is pulled back
  // toward the TCP, so the arm never returns to it at speed when the push ends.
  const Eigen::Vector3d lead = command.p - p_meas_;
  const double e_max = params_.safety.max_tracking_error;
  if (lead.norm() > e_max) pullCommand(command, p_meas_ + e_max / lead.norm() * lead, Eigen::Vector3d::Zero());
}

VectorJ Controller::feedforwardTorque(const Matrix6J& J, const ControllerOutput& out) const {
  Vector6d w;
  w << out.f_ext, out.m_ext;
  const double f_max = params_.wrench.feedforward_limit;
  if (w.head<3>().norm() > f_max) w.head<3>() *= f_max / w.head<3>().norm();
  if (w.tail<3>().norm() > 0.1 * f_max) w.tail<3>() *= 0.1 * f_max / w.tail<3>().norm();
  return J.transpose() * w;
}

bool Controller::track(const Matrix6J& J, double feedforward, double damping, ControllerOutput& out) {
  tracker_in_.q = last_q_;
  tracker_in_.qd = last_qd_;
  tracker_in_.q_c = out.joint.q;
  tracker_in_.qd_c = out.joint.qd;
  if (feedforward > 0.0)
    tracker_in_.tau_ext = feedforward * feedforwardTorque(J, out);
  else
    tracker_in_.tau_ext.setZero(model_->dof());
  if (damping > 0.0) tracker_in_.tau_ext.noalias() += (2.0 * damping) * (model_->massMatrix(last_q_) * last_qd_);
  if (adrc_)
    adrc_->update(tracker_in_, out.tracker);
  else
    ct_->update(tracker_in_, out.tracker);
  if (!out.tracker.tau.allFinite()) return false;
  out.tau = out.tracker.tau;
  return true;
}

void Controller::anchorHold(const Matrix6J& J) {
  // The joint readings are trusted after a passive hold: the stop restarts from where the arm is, as far as
  // the bounds allow, so the tracker holds it there.
  CartesianCommand c = last_command_;
  const double t = reachableFraction(c.p, p_meas_);
  c.p += t * (p_meas_ - c.p);
  // Where the pull reached the arm, at the arm's velocity: the MPIC then brakes it within the acceleration limit
  // and the bounds (a pushed arm drifting through the passive hold is caught while it moves). Where a bound
  // stopped the pull, at rest: a velocity carried over could take the next step across it.
  if (t >= 1.0) {
    c.v = J.topRows<3>() * last_qd_;
    clampNorm(c.v, constraints_.speed_limit);
  } else {
    c.v.setZero();
  }
  if (mpic_) mpic_->correct(c.p, c.v);
  if (ic_) ic_->correct(c.p, c.v);
  last_command_ = c;
  hold_offset_.setZero();
  hold_rate_.setZero();
  joint_map_->reset(last_q_);
  fault_R_ = R_meas_;
  if (adrc_) adrc_->reset(last_q_, last_qd_, last_tau_);
  if (ct_) ct_->reset(last_q_, last_qd_);
}

void Controller::holdTorque(const Matrix6J& J, ControllerOutput& out) {
  // Category-2-like stop, passive: gravity compensation and joint damping on a live q̇ (while its readings are
  // rejected, on q̇ dead-reckoned from the model, so a push on a blind arm is still damped), and a weak spring with a
  // capped error toward the braked, then held, joint command while the joint readings are trusted (a wrong q
  // must not pull the arm anywhere). Damping cannot add energy: under a push the arm yields and stops, and it
  // comes back slowly when the push ends.
  const SafetyParameters& sp = params_.safety;
  const bool joints_bad = fault_ == FaultReason::JointPosition || fault_ == FaultReason::JointVelocity;
  const VectorJ& qd = stale_qd_ > 0 ? pred_qd_ : last_qd_;
  VectorJ eta = -2.0 * sp.hold_damping * qd;
  if (!joints_bad) {
    const VectorJ e = (out.joint.q - last_q_).cwiseMax(-sp.hold_error_limit).cwiseMin(sp.hold_error_limit);
    eta += sp.hold_stiffness * sp.hold_stiffness * e;
  }
  if (!eta.allFinite()) eta.setZero(qd.size());
  out.tracker.tau_unsaturated = model_->massMatrix(last_q_) * eta + model_->gravity(last_q_);
  // While the wrench is trusted, a share hold_feedforward of it is cancelled (clamped as in operation): a push
  // that goes on when the joint readings fail is still resisted, and one that ends lets go at once.
  if (params_.wrench.joint_feedforward && fault_ != FaultReason::Wrench && fault_ != FaultReason::Internal &&
      stale_w_ == 0) {
    const VectorJ tau_ff = sp.hold_feedforward * feedforwardTorque(J, out);
    if (tau_ff.allFinite()) out.tracker.tau_unsaturated -= tau_ff;
  }
  out.tracker.saturated = detail::saturate(out.tracker.tau_unsaturated, limit_, out.tracker.tau);
  out.tau = out.tracker.tau;
}

namespace {

bool isRotation(const Eigen::Matrix3d& R) {
  return R.allFinite() && (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-6 &&
         R.determinant() > 0.0;
}

template <typename In, typename Last>
bool acceptReference(const In& in, Last& last) {
  if (in.rows() != last.rows() || in.cols() != last.cols()) return false;
  return detail::acceptSample(in, last);
}

}  // namespace

ControllerStatus Controller::update(double t, const VectorJ& q_in, const VectorJ& qd_in, const Vector6d& wrench,
                                    const ControllerReference& ref, ControllerOutput& out) {
  const auto start = std::chrono::steady_clock::now();
  out.rejected_inputs = 0;
  if (!reset_) {
    out.tau.setZero(configured() ? model_->dof() : 0);
    out.status = ControllerStatus::NotReset;
    out.mpic_status = Status::NotReset;
    return out.status;
  }
  unsigned flags = 0;
  // A time that is not finite, runs backwards or leaps ahead (> 100 periods and > 1 s) is flagged and not
  // kept, so one bad stamp cannot poison the ones after it; a stamp consistent with the previous raw one is
  // taken as a re-synchronised clock. The period used is Ts regardless.
  const double leap = std::max(1.0, 100.0 * period());
  const bool steady = std::isfinite(t) && t >= last_t_ && t - last_t_ <= leap;
  const bool resync = std::isfinite(t) && std::isfinite(raw_t_) && t >= raw_t_ && t - raw_t_ <= leap;
  if (steady || resync)
    last_t_ = t;
  else
    flags |= kInputTime;
  raw_t_ = t;
  // A reading of the wrong length is as unusable as a NaN: rejected, never indexed.
  const int n = model_->dof();
  const VectorJ nan = VectorJ::Constant(n, std::numeric_limits<double>::quiet_NaN());
  const VectorJ& q = q_in.size() == n ? q_in : nan;
  const VectorJ& qd = qd_in.size() == n ? qd_in : nan;
  flags |= validateJoints(q, qd);
  live_cycles_ = stale_q_ == 0 && stale_qd_ == 0 ? std::min(live_cycles_ + 1, 1 << 30) : 0;
  flags |= validateWrench(wrench);
  bool ref_ok = acceptReference(ref.p_d, mpic_in_.p_d);
  ref_ok = acceptReference(ref.v_d, mpic_in_.v_d) && ref_ok;
  ref_ok = acceptReference(ref.a_d, mpic_in_.a_d) && ref_ok;
  if (!ref_ok) flags |= kInputReference;
  if (isRotation(ref.R_d) && ref.w_d.allFinite() && ref.w_d.cwiseAbs().maxCoeff() < 1e3) {
    last_R_d_ = ref.R_d;
    last_w_d_ = ref.w_d;
  } else {
    flags |= kInputOrientation;
  }
  // An input rejected for safety.fault_time in a row latches a fault; it stays until reset().
  if (!faulted()) {
    if (stale_q_ >= fault_cycles_)
      fault_ = FaultReason::JointPosition;
    else if (stale_qd_ >= fault_cycles_)
      fault_ = FaultReason::JointVelocity;
    else if (stale_w_ >= fault_cycles_)
      fault_ = FaultReason::Wrench;
    if (faulted()) {
      fault_R_ = joint_map_->command().R_c;
      // The hold feeds forward less of the wrench (none after a wrench fault): the observer takes over the rest,
      // bumplessly (a push that goes on is then rejected from the first cycle, not once the observer has learnt it).
      if (adrc_ && !hold_passive_) adrc_->reset(last_q_, last_qd_, last_tau_);
    }
  }

  // Measured TCP (for frames and logs), then the sensor path.
  Matrix6J J;
  model_->kinematics(last_q_, p_meas_, R_meas_, J);
  out.tcp_position = p_meas_;
  processWrench(last_wrench_, out);

  bool limited = false;
  const bool stopping = faulted();  // latched before this cycle's stages ran
  if (!stopping) {
    flags |= prepareLimits(ref, J, out);
    // Cartesian stage.
    if (mpic_) {
      mpic_in_.f_ext = out.f_ext;
      out.mpic_status = mpic_->update(mpic_in_, mpic_out_);
      out.cartesian = mpic_out_.command;
      out.mpic_info = mpic_out_.info;
    } else {
      out.mpic_status =
          ic_->update(out.f_ext, mpic_in_.p_d.col(0), mpic_in_.v_d.col(0), mpic_in_.a_d.col(0), out.cartesian);
      out.mpic_info = SolverInfo{};
      if (params_.cartesian_law == CartesianLaw::ClampedImpedance) clampToBounds(out.cartesian);
    }
    pullLead(out.cartesian);

    // Joint map (Eq. 9) within the joint limits; what it cannot reach is fed back to the Cartesian command.
    out.joint = joint_map_->update(out.cartesian.p, out.cartesian.v, last_R_d_, last_w_d_, out.m_ext);
    limited = out.joint.info.limited;
    if (limited || out.joint.info.position_error > 1e-4) {
      pullCommand(out.cartesian, out.joint.p_reach, out.joint.v_reach);
    }

    // Joint tracking (Eq. 10-13 or Eq. 2-3); the feed-forward uses only the validated, filtered wrench.
    if (!(track(J, params_.wrench.joint_feedforward ? 1.0 : 0.0, 0.0, out) && out.cartesian.p.allFinite() &&
          out.joint.q.allFinite())) {
      fault_ = FaultReason::Internal;
      fault_R_ = joint_map_->command().R_c;
    }
  }
  if (stopping) {
    // Controlled stop: brake the command within the acceleration limit (force and reference ignored), hold it;
    // with the joint tracker while the joint readings are trusted, else passively.
    bool active = params_.safety.active_hold && !passive_only_ && fault_ != FaultReason::Internal &&
                  live_cycles_ >= fault_cycles_;
    if (active && hold_passive_) {
      // From the passive hold once the arm is within the speed limit (and every joint within a share of its
      // own): the hold restarts at the arm's velocity, and the MPIC brakes it.
      const SafetyParameters& sp = params_.safety;
      const bool slow = (J.topRows<3>() * last_qd_).norm() <= sp.hold_restart_speed * constraints_.speed_limit &&
                        (last_qd_.array().abs() <= sp.hold_restart_joint_speed * qd_max_.array()).all();
      if (slow)
        anchorHold(J);
      else
        active = false;
    }
    // The constraint values of the last cycle before the stop stay: a stopped arm is not moved by a wall (nor
    // turned away from a person) while a sensor it would move by is in doubt.
    if (mpic_) {
      out.mpic_status = mpic_->brake(mpic_out_);
      out.cartesian = mpic_out_.command;
      out.mpic_info = mpic_out_.info;
    } else {
      // The clamped law's own state is not what it sent: stop from the command that left the controller.
      ic_->correct(last_command_.p, last_command_.v);
      ic_->brake(constraints_.acceleration_limit, out.cartesian);
      out.mpic_info = SolverInfo{};
      out.mpic_status = Status::Solved;
    }
    hold_passive_ = !active;
    if (active) {
      pullLead(out.cartesian);
      yieldHold(out.cartesian, out.f_ext);
    } else {
      hold_offset_.setZero();
      hold_rate_.setZero();
    }
    out.joint = joint_map_->update(out.cartesian.p, out.cartesian.v, fault_R_, Eigen::Vector3d::Zero(),
                                   Eigen::Vector3d::Zero());
    if (active) {
      // An arm pushed away from the held command (further than the command may follow: past a bound, or by more
      // than max_tracking_error) is tracked back with its error scaled to hold_return_error at the TCP, so it
      // comes back slowly, never sprung back; the observer still cancels the push.
      const double lead = (out.cartesian.p - p_meas_).norm(), e_max = params_.safety.hold_return_error;
      if (lead > e_max) {
        out.joint.q = last_q_ + (e_max / lead) * (out.joint.q - last_q_);
        out.joint.qd.setZero();
      }
    }
    // Part of the wrench feed-forward while the wrench is trusted: it resists a push, and lets go when the push
    // does, at once for that part (the observer alone lags both). The whole of it would, against a rigid
    // surface, cancel the reaction to the arm's own push, which then grows until the torque saturates (the
    // held command does not yield to the force); below one that loop converges.
    const double ff = params_.wrench.joint_feedforward && fault_ != FaultReason::Wrench && stale_w_ == 0
                          ? params_.safety.hold_feedforward
                          : 0.0;
    if (!(active && track(J, ff, params_.safety.hold_damping, out))) {
      if (active) fault_ = FaultReason::Internal;  // the tracker failed: the passive hold from now on
      holdTorque(J, out);
    } else {
      // An active hold that saturates for safety.fault_time cannot hold (a push that overpowers the arm, an
      // obstacle the tracker winds up against): passive from the next cycle on, until reset().
      hold_saturated_ = out.tracker.saturated ? hold_saturated_ + 1 : 0;
      if (hold_saturated_ >= fault_cycles_) passive_only_ = true;
    }
  } else if (faulted()) {
    holdTorque(J, out);  // a stage failed this cycle: its command and joint map have already advanced once
  }
  // Last guard: whatever happened upstream, a finite torque within the limits leaves.
  bool saturated = out.tracker.saturated;
  if (!out.tau.allFinite()) saturated = detail::saturate(model_->gravity(last_q_), limit_, out.tau) || saturated;
  if (!out.tau.allFinite()) out.tau.setZero(n);
  last_tau_ = out.tau;
  last_command_ = out.cartesian;
  if (fault_ != FaultReason::Wrench && stale_w_ == 0) {
    Vector6d w;
    w << out.f_ext, out.m_ext;
    push_tau_.noalias() = J.transpose() * w;
    if (!push_tau_.allFinite()) push_tau_.setZero();
  } else {
    push_tau_.setZero();
  }

  out.rejected_inputs = flags;
  out.fault_reason = fault_;
  out.stale_cycles = std::max({stale_q_, stale_qd_, stale_w_});
  if (faulted())
    out.status = ControllerStatus::Fault;
  else if (flags != 0)
    out.status = ControllerStatus::InvalidInput;
  else if (out.mpic_status == Status::Infeasible || out.mpic_status == Status::MaxIterations ||
           out.mpic_status == Status::OverBudget)
    out.status = ControllerStatus::Fallback;
  else if (out.mpic_status == Status::SolvedSoft)
    out.status = ControllerStatus::Recovering;
  else if (limited)
    out.status = ControllerStatus::JointLimited;
  else if (out.joint.info.damping > 0.0)
    out.status = ControllerStatus::NearSingularity;
  else if (saturated)
    out.status = ControllerStatus::TorqueSaturated;
  else
    out.status = ControllerStatus::Ok;
  out.update_time_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
  return out.status;
}

}  // namespace mpic
