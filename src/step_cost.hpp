// Internal: the time-budget estimate of a kind of step of a QP solver (qp_dual.cpp, axis_ipm.cpp). A step begins
// only when kStepMargin times its estimated cost fits in the time left, so a solve returns within its limit, not one
// step after it.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>

namespace mpic {

constexpr int kStepWindow = 32;      // steps of a kind whose largest cost rate is the estimate
constexpr double kStepMargin = 1.5;  // a step begins when this many times its estimated cost fits

/// The cost of a kind of step as a rate per unit of its work (the work counted by the solver from its sizes). The
/// rate is the largest of the last kStepWindow steps of the kind (a preempted step counts, and is forgotten after
/// kStepWindow more); before any was measured, the calibration's (fill()).
struct StepCost {
  std::array<double, kStepWindow> recent{};  // [s per unit of work]
  int next = 0;
  double rate = 0.0;
  double work = 0.0;  // of the step under way, and when it began
  std::chrono::steady_clock::time_point begun;
  bool filled = false;  // fill() was called (a calibration, or the first recordCapped())
  void fill(double r) {
    recent.fill(r);
    rate = r;
    filled = true;
  }
  void record(double r) {
    recent[next] = r;
    next = (next + 1) % kStepWindow;
    rate = *std::max_element(recent.begin(), recent.end());
  }
  /// A measurement that may be an outlier, for a cost that nothing refuses (and so nothing would ever make forget
  /// a preempted one but the window): taken at most `cap` times the window's median, so that one preempted
  /// measurement raises the estimate by that much at most; the first one fills the window.
  void recordCapped(double r, double cap) {
    if (!filled) return fill(r);
    record(std::min(r, cap * median()));
  }
  /// Whether a step of `work`, begun `elapsed_s` into a solve, ends within `limit_s` on this estimate with the
  /// margin; refused() when not.
  bool affords(double elapsed_s, double work_of_step, double limit_s) {
    if (elapsed_s + kStepMargin * rate * work_of_step <= limit_s) return true;
    refused();
    return false;
  }
  /// A step refused on this estimate: its largest rate gives way to the median of the window, so that one slow
  /// (preempted) step does not keep a kind refused for ever (a refused step is not run, so nothing new is measured);
  /// an estimate made of similar rates stays as it is.
  void refused() {
    *std::max_element(recent.begin(), recent.end()) = median();
    rate = *std::max_element(recent.begin(), recent.end());
  }
  double median() const {
    std::array<double, kStepWindow> sorted = recent;
    std::nth_element(sorted.begin(), sorted.begin() + kStepWindow / 2, sorted.end());
    return sorted[kStepWindow / 2];
  }
};

}  // namespace mpic
