// The tracking margin: the MPIC's bounds hold on the command p_c, v_c, and the arm follows the command with an
// error. This stage measures that error along each constraint row and tightens the row by a bound on it (robust
// MPC's tube), so the arm, not only the command, stays inside (docs/tracking-margin.md).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "mpic/fields.hpp"
#include "mpic/mpic.hpp"
#include "mpic/parameters.hpp"

namespace mpic {

/// Constraint tightening by what the arm's tracking can miss. Along each row's unit normal n the stage keeps the
/// envelope of the measured deviation of the arm from the command it was sent, |n·(p_TCP − p_c)| (velocity rows:
/// |n·(v_TCP − v_c)|, the speed limit: |‖v_TCP‖ − ‖v_c‖|): its peak, decaying with decay_time once the deviation
/// shrinks. A row within `near` of the command takes the margin gain × envelope, within [floor, cap]; a far row none.
/// The margin grows at most at `rate` and is planned over the horizon (step k's this cycle at most step k+1's of the
/// last), so the last plan, shifted, keeps it: the tightened problem stays feasible where the bounds are. It falls at
/// once. A position row whose arm stays beyond the command's tightened level by most of the margin, with the measured
/// force pushing it outward by more than hold_force, for hold_time, is held there (by a surface, by a push it cannot
/// move against; meanwhile, pressed there by a quarter of that, it teaches the envelope nothing): holding the command
/// off would only wind the tracker up against it, so that row's margin is released, and learnt again once the arm has
/// come off the level by as much. A row whose arm is pinned at the bound (at it while the command keeps off, for
/// yield_time) gives way to the outward force by force / yield_stiffness; an arm that follows its command under a push
/// keeps the whole margin. Why it bounds the error: the tracker (ADRC) rejects what it can and leaves an error
/// set by the command's motion, the force and the plant's friction; while these stay within what the envelope's memory
/// saw, so does the error (the paper's runs: a periodic stick-slip at the bound of ±0.2 mm, a lag of a few tenths of a
/// millimetre at the corners). A new excitation larger than any recent one is not foreseen: it is learnt as it happens.
struct TrackingMarginParameters {
#define MPIC_TRACKING_MARGIN_FIELDS(F)                                                                                 \
  F(bool, enabled, true, Range{}, "", "tighten the MPIC's bounds by what the arm's tracking of the command misses")    \
  F(double, gain, 1.5, Range::atLeast(0), "", "the margin: this times the envelope of the measured deviation")         \
  F(double, decay_time, 2.0, Range::above(0), "s", "the envelope's time constant once the deviation shrinks")          \
  F(double, position_floor, 0.0, Range::atLeast(0), "m", "the least margin of a position row near the command")        \
  F(double, position_cap, 0.002, Range::atLeast(0), "m", "the largest margin of a position row")                       \
  F(double, velocity_floor, 0.0, Range::atLeast(0), "m/s", "the least margin of a velocity row or the speed limit")    \
  F(double, velocity_cap, 0.01, Range::atLeast(0), "m/s", "the largest margin of a velocity row or the speed limit")   \
  F(double, position_rate, 0.01, Range::above(0), "m/s", "a position margin grows at most this fast")                  \
  F(double, velocity_rate, 0.1, Range::above(0), "m/s²", "a velocity margin grows at most this fast")                  \
  F(double, near, 0.02, Range::atLeast(0), "m",                                                                        \
    "a position row takes a margin while the command is within this of its level (at step 1 or Np)")                   \
  F(double, near_speed, 0.05, Range::atLeast(0), "m/s", "a velocity row or the speed limit: the same, in speed")       \
  F(double, hold_time, 0.1, Range::above(0), "s",                                                                      \
    "a position row's arm beyond the command's tightened level by most of the margin, pushed outward by more than "    \
    "hold_force, this long is held there: the margin is released")                                                     \
  F(double, hold_force, 20.0, Range::atLeast(0), "N", "... the force along the outward normal that holds it")          \
  F(double, yield_stiffness, 1e5, Range::above(0).orInf(), "N/m",                                                      \
    "a position margin gives way to the force pushing the arm outward while the arm is pinned at the bound: less by "  \
    "force / this; inf: never")                                                                                        \
  F(double, yield_clearance, 1e-5, Range::atLeast(0), "m",                                                             \
    "... pinned: the arm beyond the bound by less than this, and inside it by less than this plus a fifth of how far " \
    "the command (or its planned margin) keeps off it")                                                                \
  F(double, yield_time, 0.05, Range::atLeast(0), "s", "... for this long")                                             \
  F(bool, lag, true, Range{}, "",                                                                                      \
    "a position level that moves inward over the preview takes, besides, the arm's lag behind a moving command: "      \
    "gain × the estimated lag time × the level's inward speed at each step")                                           \
  F(double, lag_time_cap, 0.05, Range::atLeast(0), "s", "the largest lag time the estimate takes")                     \
  F(double, lag_rate, 0.02, Range::above(0), "m/s",                                                                    \
    "the lag margin grows at most this fast (the command must follow it within its acceleration limit)")               \
  F(bool, position, true, Range{}, "", "the axes' position bounds take a margin")                                      \
  F(bool, halfspaces, true, Range{}, "", "the position half-spaces (walls, reach sphere, SSM keep-outs) take one")     \
  F(bool, velocity, true, Range{}, "", "the axes' velocity bounds take one")                                           \
  F(bool, velocity_halfspaces, true, Range{}, "", "the velocity half-spaces (PFL's row) take one")                     \
  F(bool, speed, true, Range{}, "", "the speed limit takes one")
  MPIC_FIELDS(TrackingMarginParameters, MPIC_TRACKING_MARGIN_FIELDS)
  static constexpr const char* kDoc = "Constraint tightening by the arm's tracking error (the bound on the arm).";
  void validate(const std::string& prefix = "") const;
};

/// What the stage reads each cycle: the arm's TCP, and the command the arm was sent last cycle (what it follows).
struct TrackingSample {
  const Eigen::Vector3d& p_tcp;     //!< FK(q) [m]
  const Eigen::Vector3d& v_tcp;     //!< J_v q̇ [m/s]
  const CartesianCommand& command;  //!< p_c, v_c sent last cycle
  const Eigen::Vector3d& f_ext;     //!< the measured external force at the TCP, base frame [N]
};

/// The margins applied this cycle, at step 1 (what the command keeps now).
struct TrackingMarginInfo {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  //!< each axis' position rows [m]
  double halfspace = 0.0;                              //!< the largest of the position half-spaces' [m]
  double lag_time = 0.0;                               //!< the arm's estimated lag behind a moving command [s]
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  //!< each axis' velocity rows [m/s]
  double velocity_halfspace = 0.0;                     //!< the largest of the velocity half-spaces' [m/s]
  double speed = 0.0;                                  //!< the speed limit's [m/s]
};

class TrackingMargin {
 public:
  TrackingMargin() = default;
  /// For the rows of `constraints` (the limit composer's), Np steps of `period`. Throws MpicError.
  TrackingMargin(const TrackingMarginParameters& params, const ConstraintParameters& constraints, int Np,
                 double period);

  /// Forgets the envelopes and the margins (a reset of the controller).
  void reset();
  /// One cycle: the envelopes from `sample`, then this cycle's margins into in.margins (for the levels the limit
  /// composer put into in.limits: a field left empty is far from the command, half-spaces without their values take
  /// none) and the speed margin off in.speed_limit; `configured_speed` is
  /// mpic.constraints.speed_limit. Disabled: in.margins empty, in.speed_limit untouched. No allocation.
  void update(const TrackingSample& sample, double configured_speed, MpicInput& in);
  /// The MPIC dropped the margins this cycle (SolverInfo::margin_dropped): they grow again from zero.
  void dropped();
  /// The margins of the last update.
  const TrackingMarginInfo& info() const { return info_; }
  /// How many times since the reset a row's margin was released because the arm was held beyond it (hold_time).
  long released() const { return released_; }
  /// The share of a margin the arm must stay beyond the tightened level by to count as held.
  static constexpr double kHeldShare = 0.8;
  /// An arm pressed beyond by more than this share of hold_force teaches the envelope nothing meanwhile.
  static constexpr double kPressShare = 0.25;
  bool enabled() const { return params_.enabled; }

 private:
  /// One row's margins over the horizon: `target` where it is near (else 0), growing from the last cycle's at most
  /// `rate` per step, into `out` (1 × Np); returns step 1's.
  template <typename Last, typename Out>
  double plan(double target, bool near, double rate, Last&& last, Out&& out) const;
  /// The same with a target per step, target(k) for step k + 1; `out` may be `last` itself (step k reads step k + 1
  /// before it is written).
  template <typename Target, typename Last, typename Out>
  double planSteps(Target&& target, bool near, double rate, Last&& last, Out&& out) const;
  using Plans = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  /// The envelope's step: the deviation's size or the decayed peak.
  void envelope(double& env, double deviation) const;
  /// gain × envelope within [floor, cap].
  double target(double env, double floor, double cap) const;
  /// The arm is at the bound: beyond it by less than yield_clearance, inside it by less than yield_clearance plus
  /// 1 − kHeldShare of how far the command keeps off it (`command_clearance`: the command's or its planned margin's).
  /// Held there for yield_time, it does not follow the command away from the bound: something at the bound holds it.
  bool pinned(double arm_clearance, double command_clearance) const;
  /// A row's pin timer (`timer`) on with `pinned` this cycle: whether its margin yields (pinned for yield_time).
  bool yields(double& timer, bool pinned) const;
  /// A position margin given way to the force pushing the arm outward (yield_stiffness), never below 0, while the arm
  /// is pinned (`pinned`: yields): held against an obstacle at the bound the command lies in it by no more than
  /// force / stiffness, which a tracker's observer would wind up against however shallow. An arm that follows its
  /// command under a push, or is pushed through the bound, keeps all of it.
  double yielded(double margin, double force, bool pinned) const;
  /// A position row whose arm stays beyond the level the command keeps (`beyond`) by most of the margin, pushed
  /// outward by more than hold_force, for hold_time, is held: its margin is released (`last_plan` zeroed, `locked`
  /// set) until the arm has come off the level by as much. Returns whether the envelope learns this cycle.
  template <typename Last>
  bool learns(double& timer, double& locked, double beyond, double force, double margin, double& env, Last&& last_plan);
  /// The axes' position and velocity rows into out.position, out.velocity; e, ev: the arm's deviation from the
  /// command, p_TCP − p_c and v_TCP − v_c.
  void axes(const TrackingSample& sample, const Eigen::Vector3d& e, const Eigen::Vector3d& ev,
            const ConstraintValues& limits, RowMargins& out);
  /// One kind of half-space rows (position: `held` and `locked` given; velocity: nullptr).
  struct HalfSpaceRows {
    const Eigen::Matrix3Xd& normals;
    const Eigen::MatrixXd& offsets;
    const Eigen::Vector3d& x;          // the command's p_c or v_c
    const Eigen::Vector3d& deviation;  // the arm's from it
    bool on;
    double near, floor, cap, rate;
    Eigen::VectorXd& env;
    Plans& last;
    Eigen::MatrixXd& to;
    Eigen::VectorXd* held;
    Eigen::VectorXd* locked;
    Eigen::VectorXd* pinned;
  };
  /// Their margins into rows.to; the largest at step 1.
  double halfspaces(const HalfSpaceRows& rows, const TrackingSample& sample);
  /// The lag margin of a level moving inward at `speed` [m/s] (0 where it does not): gain × lag time × speed, within
  /// position_cap.
  double lagMargin(double speed) const;

  // The lag time's estimate: the least-squares fit of the deviation to −τ v_c, Σ −e·v_c over Σ |v_c|², both
  // decaying with decay_time.
  double lag_ev_ = 0.0, lag_vv_ = 0.0, lag_ = 0.0;

  TrackingMarginParameters params_;
  int Np_ = 0;
  double period_ = kDefaultPeriod;
  double decay_ = 0.0;  // exp(−period / decay_time)
  // The envelopes: per axis, per half-space, per velocity half-space, of the speed.
  Eigen::Vector3d env_p_ = Eigen::Vector3d::Zero(), env_v_ = Eigen::Vector3d::Zero();
  Eigen::VectorXd env_h_, env_vh_;
  double env_s_ = 0.0;
  // The margins planned last cycle, one row per constraint row (steps 1…Np): axes, half-spaces, velocity axes,
  // velocity half-spaces.
  Plans last_p_, last_h_, last_v_, last_vh_;
  Plans lag_p_, lag_h_;  // the lag margins planned (axes, position half-spaces), each cycle over the last one's
  double speed_margin_ = 0.0;
  // How long each position row's arm has been held beyond its tightened level (hold_time), and the releases.
  Eigen::Vector3d held_p_ = Eigen::Vector3d::Zero();
  Eigen::VectorXd held_h_;
  // How long each position row's arm has been pinned at the bound (yield_time).
  Eigen::Vector3d pinned_p_ = Eigen::Vector3d::Zero();
  Eigen::VectorXd pinned_h_;
  // After a release: the margin released (0: learning), until the arm has come off the level by as much.
  Eigen::Vector3d locked_p_ = Eigen::Vector3d::Zero();
  Eigen::VectorXd locked_h_;
  long released_ = 0;
  TrackingMarginInfo info_;
};

}  // namespace mpic
