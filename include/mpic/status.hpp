// Outcomes of a real-time update: the real-time path reports, it never throws.
#pragma once

namespace mpic {

enum class Status {
  Solved,               //!< constrained QP solved; the command satisfies every bound
  SolvedUnconstrained,  //!< the IC optimum violated nothing, the solver was skipped
  SolvedSoft,           //!< hard set infeasible: least-excess (exact-penalty) solution applied
  Infeasible,           //!< no usable solution: fallback applied (previous plan shifted)
  MaxIterations,        //!< solver hit its iteration limit: fallback applied
  InvalidInput,         //!< non-finite or absurd input replaced by the last valid sample
  NotReset,             //!< update before reset: nothing commanded
};

const char* toString(Status s);

/// True when the command that left the controller is an optimum of the MPIC problem.
inline bool isSolved(Status s) {
  return s == Status::Solved || s == Status::SolvedUnconstrained || s == Status::SolvedSoft;
}

}  // namespace mpic
