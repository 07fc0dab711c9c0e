#include "mpic/fields.hpp"

#include <cmath>

namespace mpic {

bool Range::accepts(double x) const {
  if (any) return !std::isnan(x);
  if (inf_off && x == kInf) return true;
  if (!std::isfinite(x)) return false;
  return (lo_open ? x > lo : x >= lo) && (hi_open ? x < hi : x <= hi);
}

std::string Range::describe(bool integer) const {
  if (any) return "must be a number (±inf: no bound)";
  using detail::formatNumber;
  const bool bare = inf_off || integer;  // "finite" says nothing about an integer
  std::string s = bare ? "must be" : "must be finite";
  const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
  if (has_lo && has_hi)
    s += std::string(bare ? " in " : " and in ") + (lo_open ? "(" : "[") + formatNumber(lo) + ", " + formatNumber(hi) +
         (hi_open ? ")" : "]");
  else if (has_lo)
    s += std::string(bare ? " " : " and ") + (lo_open ? "> " : ">= ") + formatNumber(lo);
  else if (has_hi)
    s += std::string(bare ? " " : " and ") + (hi_open ? "< " : "<= ") + formatNumber(hi);
  if (inf_off) s += " (inf = off)";
  return s;
}

void validatePeriod(double period, const std::string& field) {
  detail::checkNumber(field, period, Range::openClosed(0, 1), "s");
}

namespace detail {
void checkNumber(const std::string& field, double value, const Range& range, const char* unit, bool integer) {
  if (!range.accepts(value))
    fail(field, value, range.describe(integer) + (*unit ? std::string(" [") + unit + "]" : ""));
}
}  // namespace detail

}  // namespace mpic
