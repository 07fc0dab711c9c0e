// The one exception type of the library: thrown only while configuring, never on the real-time path.
#pragma once

#include <Eigen/Core>
#include <stdexcept>
#include <string>

namespace mpic {

/// Raised by configuration and validation. The message names the field, the value and what is allowed.
class MpicError : public std::invalid_argument {
 public:
  explicit MpicError(const std::string& what) : std::invalid_argument(what) {}
};

namespace detail {
/// A double as a person would write it (round-trip exact).
std::string formatNumber(double value);
/// "field = value: must be allowed", the common shape of every validation message.
[[noreturn]] void fail(const std::string& field, double value, const std::string& allowed);
[[noreturn]] void fail(const std::string& field, const std::string& value, const std::string& allowed);
/// Every entry finite and > 0, else fail("field[i]", value, "must be finite and > 0 " + unit).
void requirePositive(const std::string& field, const Eigen::Ref<const Eigen::VectorXd>& v, const std::string& unit);
}  // namespace detail

}  // namespace mpic
