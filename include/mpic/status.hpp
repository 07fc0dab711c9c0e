// Outcomes of a real-time update: the real-time path reports, it never throws.
#pragma once

#include "mpic/fields.hpp"

namespace mpic {

#define MPIC_STATUS(E)                                                                                      \
  E(Solved, "solved", "constrained QP solved; the command satisfies every bound")                           \
  E(SolvedUnconstrained, "solved_unconstrained", "the IC optimum violated nothing, the solver was skipped") \
  E(SolvedSoft, "solved_soft", "hard set infeasible: least-excess (exact-penalty) solution applied")        \
  E(Infeasible, "infeasible", "no usable solution: fallback applied (braking plan)")                        \
  E(MaxIterations, "max_iterations", "solver hit its iteration or work limit: fallback applied")            \
  E(InvalidInput, "invalid_input", "non-finite or absurd input replaced by the last valid sample")          \
  E(NotReset, "not_reset", "update before reset: nothing commanded")                                        \
  E(OverBudget, "over_budget",                                                                              \
    "the solves ran out of solver.time_budget_us: fallback applied (the previous plan shifted, then braking)")
MPIC_ENUM(Status, MPIC_STATUS)

/// True when the command that left the controller is an optimum of the MPIC problem.
inline bool isSolved(Status s) {
  return s == Status::Solved || s == Status::SolvedUnconstrained || s == Status::SolvedSoft;
}

}  // namespace mpic
