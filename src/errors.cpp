#include "mpic/errors.hpp"

#include <sstream>

namespace mpic::detail {

void fail(const std::string& field, double value, const std::string& allowed) {
  std::ostringstream os;
  os.precision(17);
  os << field << " = " << value << ": " << allowed;
  throw MpicError(os.str());
}

void fail(const std::string& field, const std::string& value, const std::string& allowed) {
  throw MpicError(field + " = " + value + ": " + allowed);
}

}  // namespace mpic::detail
