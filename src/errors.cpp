#include "mpic/errors.hpp"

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

}  // namespace mpic::detail
