#include "mpic/controller_parameters.hpp"

#include "mpic/errors.hpp"

namespace mpic {

using detail::fail;

void SafetyParameters::validate(const std::string& prefix) const {
  validateFields(*this, prefix);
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

}  // namespace mpic
