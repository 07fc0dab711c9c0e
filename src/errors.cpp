#include "mpic/errors.hpp"

#include <cmath>
#include <sstream>
#include <string>

namespace mpic::detail {

std::string formatNumber(double value) {
  // The shortest of 15 or 17 significant digits that reads back as the same double.
  for (int digits : {15, 17}) {
    std::ostringstream os;
    os.precision(digits);
    os << value;
    if (digits == 17 || std::stod(os.str()) == value) return os.str();
  }
  return "";
}

void fail(const std::string& field, double value, const std::string& allowed) {
  throw MpicError(field + " = " + formatNumber(value) + ": " + allowed);
}

void fail(const std::string& field, const std::string& value, const std::string& allowed) {
  throw MpicError(field + " = " + value + ": " + allowed);
}

void requirePositive(const std::string& field, const Eigen::Ref<const Eigen::VectorXd>& v, const std::string& unit) {
  for (Eigen::Index i = 0; i < v.size(); ++i)
    if (!(std::isfinite(v[i]) && v[i] > 0.0))
      fail(field + "[" + std::to_string(i) + "]", v[i], "must be finite and > 0 " + unit);
}

}  // namespace mpic::detail
