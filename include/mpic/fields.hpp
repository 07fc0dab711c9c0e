// One definition per parameter. Each parameter struct lists its fields once, as the rows of a table
//   F(type, name, default, range, unit, doc)
// and MPIC_FIELDS turns the table into the members (with their defaults) and a visitor over them. Validation
// (validateFields), the Python bindings, YAML load/dump, the schema and the docs' parameter reference all
// walk that visitor, so adding a field is one row plus its use. Enums likewise: one table of
// (enumerator, name, doc) rows gives the enum, toString, fromString and the bindings.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <limits>
#include <ostream>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "mpic/errors.hpp"

namespace mpic {

constexpr double kInf = std::numeric_limits<double>::infinity();
/// The paper's control period (500 Hz); the default of ControllerParameters::period [s].
constexpr double kDefaultPeriod = 0.002;

/// The values a number (or each entry of a vector) may take: an interval, finite unless `inf_off`, where
/// +inf is also accepted and means "off".
struct Range {
  double lo = -kInf, hi = kInf;
  bool lo_open = false, hi_open = false;
  bool inf_off = false;
  bool any = false;  //!< no restriction at all (±inf allowed): axis bounds

  static constexpr Range unrestricted() { return {-kInf, kInf, false, false, false, true}; }
  static constexpr Range finite() { return {}; }
  static constexpr Range above(double lo) { return {lo, kInf, true, false}; }
  static constexpr Range atLeast(double lo) { return {lo, kInf, false, false}; }
  static constexpr Range closed(double lo, double hi) { return {lo, hi, false, false}; }
  static constexpr Range open(double lo, double hi) { return {lo, hi, true, true}; }
  static constexpr Range openClosed(double lo, double hi) { return {lo, hi, true, false}; }
  static constexpr Range closedOpen(double lo, double hi) { return {lo, hi, false, true}; }
  /// The same range, plus +inf meaning "off".
  constexpr Range orInf() const { return {lo, hi, lo_open, hi_open, true, any}; }

  bool accepts(double x) const;
  /// "must be finite and > 0", "must be in (0, 1]", "must be > 0 (inf = off)", ...
  std::string describe(bool integer = false) const;
};

/// Throws MpicError unless `period` is a usable control period (finite, in (0, 1] s).
void validatePeriod(double period, const std::string& field = "period");

/// Type traits the visitors dispatch on.
template <class T, class = void>
struct HasFields : std::false_type {};
template <class T>
struct HasFields<T, std::void_t<decltype(T::visitFields(std::declval<int&>()))>> : std::true_type {};

template <class T>
struct IsEigenMatrix : std::false_type {};
template <class S, int R, int C, int O, int MR, int MC>
struct IsEigenMatrix<Eigen::Matrix<S, R, C, O, MR, MC>> : std::true_type {};

template <class T>
struct IsStdVector : std::false_type {};
template <class T>
struct IsStdVector<std::vector<T>> : std::true_type {};

template <class E>
struct EnumEntry {
  E value;
  const char* name;  //!< as written in YAML, the bindings and the logs
  const char* doc;
};

/// Every field of `obj` checked against its range (entries of vectors one by one, nested structs through
/// their own validate), the message naming `prefix.field[i]`.
template <class T>
void validateFields(const T& obj, const std::string& prefix);

namespace detail {
inline std::string join(const std::string& prefix, const std::string& name) {
  return prefix.empty() ? name : prefix + "." + name;
}
void checkNumber(const std::string& field, double value, const Range& range, const char* unit, bool integer = false);

template <class E>
const auto& entries() {
  return enumEntries(E{});
}

struct FieldValidator {
  const void* obj;
  std::string prefix;
  template <class T, class M>
  void operator()(const char* name, M T::*member, const Range& range, const char* unit, const char*) const {
    const M& value = static_cast<const T*>(obj)->*member;
    const std::string field = join(prefix, name);
    if constexpr (HasFields<M>::value) {
      value.validate(field);
    } else if constexpr (std::is_same_v<M, bool>) {
    } else if constexpr (std::is_enum_v<M>) {
      bool known = false;
      for (const auto& e : entries<M>()) known = known || e.value == value;
      if (!known) fail(field, static_cast<double>(value), "is not a known value");
    } else if constexpr (std::is_arithmetic_v<M>) {
      checkNumber(field, static_cast<double>(value), range, unit, std::is_integral_v<M>);
    } else if constexpr (IsEigenMatrix<M>::value) {
      for (Eigen::Index i = 0; i < value.rows(); ++i)
        for (Eigen::Index j = 0; j < value.cols(); ++j)
          checkNumber(field + "[" + std::to_string(i) + "]" + (value.cols() > 1 ? "[" + std::to_string(j) + "]" : ""),
                      value(i, j), range, unit);
    } else {  // a std::vector of structs
      for (std::size_t j = 0; j < value.size(); ++j) value[j].validate(field + "[" + std::to_string(j) + "]");
    }
  }
};
}  // namespace detail

template <class T>
void validateFields(const T& obj, const std::string& prefix) {
  T::visitFields(detail::FieldValidator{&obj, prefix});
}

/// The name of an enumerator as in YAML and the logs ("?" for a value outside the table).
template <class E, class = decltype(enumEntries(E{}))>
const char* toString(E value) {
  for (const auto& e : enumEntries(E{}))
    if (e.value == value) return e.name;
  return "?";
}

/// The enumerator named `name`; throws MpicError naming `field` and listing the names.
template <class E>
E enumFromString(const std::string& name, const std::string& field) {
  std::string names;
  for (const auto& e : enumEntries(E{})) {
    if (name == e.name) return e.value;
    names += std::string(names.empty() ? "" : ", ") + e.name;
  }
  detail::fail(field, "'" + name + "'", "must be one of " + names);
}

namespace detail {
template <class M>
void printValue(std::ostream& os, const M& v) {
  if constexpr (std::is_same_v<M, bool>)
    os << (v ? "True" : "False");
  else if constexpr (std::is_enum_v<M>)
    os << "'" << toString(v) << "'";
  else if constexpr (std::is_arithmetic_v<M>)
    os << formatNumber(static_cast<double>(v));
  else if constexpr (IsEigenMatrix<M>::value) {
    os << "[";
    for (Eigen::Index i = 0; i < v.rows(); ++i) {
      if (v.cols() > 1) os << (i ? ", [" : "[");
      for (Eigen::Index j = 0; j < v.cols(); ++j)
        os << (j || (v.cols() == 1 && i) ? ", " : "") << formatNumber(v(i, j));
      if (v.cols() > 1) os << "]";
    }
    os << "]";
  } else if constexpr (HasFields<M>::value) {
    bool first = true;
    os << "{";
    M::visitFields([&](const char* name, auto M::*member, const Range&, const char*, const char*) {
      os << (first ? "" : ", ") << name << "=";
      printValue(os, v.*member);
      first = false;
    });
    os << "}";
  } else {
    os << "[";
    for (std::size_t j = 0; j < v.size(); ++j) {
      if (j) os << ", ";
      printValue(os, v[j]);
    }
    os << "]";
  }
}

}  // namespace detail

namespace detail {
template <class M>
bool sameValue(const M& a, const M& b) {
  if constexpr (IsEigenMatrix<M>::value)
    return a.size() == b.size() && (a.array() == b.array()).all();
  else if constexpr (HasFields<M>::value) {
    bool same = true;
    M::visitFields([&](const char*, auto M::*member, const Range&, const char*, const char*) {
      same = same && sameValue(a.*member, b.*member);
    });
    return same;
  } else if constexpr (IsStdVector<M>::value) {
    if (a.size() != b.size()) return false;
    for (std::size_t j = 0; j < a.size(); ++j)
      if (!sameValue(a[j], b[j])) return false;
    return true;
  } else {
    return a == b;
  }
}
}  // namespace detail

/// Every field, as {name=value, ...} (vectors as [a, b, c], enums by name): printable parameters.
template <class T, std::enable_if_t<HasFields<T>::value, int> = 0>
std::string toString(const T& value) {
  std::ostringstream os;
  detail::printValue(os, value);
  return os.str();
}

/// Field-wise equality (vectors entry by entry, nested structs and lists recursively).
template <class T, std::enable_if_t<HasFields<T>::value, int> = 0>
bool operator==(const T& a, const T& b) {
  return detail::sameValue(a, b);
}
template <class T, std::enable_if_t<HasFields<T>::value, int> = 0>
bool operator!=(const T& a, const T& b) {
  return !detail::sameValue(a, b);
}
}  // namespace mpic

#define MPIC_DECLARE_FIELD(type, name, init, range, unit, doc) type name = init;
#define MPIC_VISIT_FIELD(type, name, init, range, unit, doc) v(#name, &Self::name, range, unit, doc);
/// Members with their defaults, and `visitFields(v)` calling v(name, &T::member, range, unit, doc) per row.
#define MPIC_FIELDS(Struct, TABLE) \
  TABLE(MPIC_DECLARE_FIELD)        \
  template <class V>               \
  static void visitFields(V&& v) { \
    using Self = Struct;           \
    TABLE(MPIC_VISIT_FIELD)        \
  }

#define MPIC_ENUMERATOR(value, name, doc) value,
#define MPIC_ENUM_ENTRY(value, name, doc) {Enum::value, name, doc},
#define MPIC_COUNT_ENTRY(value, name, doc) +1
/// enum class Name { ... } from a table of E(enumerator, "name", "doc") rows, and its name table.
#define MPIC_ENUM(Name, TABLE)                                                                                   \
  enum class Name { TABLE(MPIC_ENUMERATOR) };                                                                    \
  inline const std::array<::mpic::EnumEntry<Name>, 0 TABLE(MPIC_COUNT_ENTRY)>& enumEntries(Name) {               \
    using Enum = Name;                                                                                           \
    static const std::array<::mpic::EnumEntry<Name>, 0 TABLE(MPIC_COUNT_ENTRY)> table{{TABLE(MPIC_ENUM_ENTRY)}}; \
    return table;                                                                                                \
  }
