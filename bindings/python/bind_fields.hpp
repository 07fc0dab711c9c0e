// Bindings derived from the field tables (mpic/fields.hpp): every parameter struct and enum is bound by
// walking its table, so a new field needs no binding code. Each struct gets its fields as properties (the
// setters take any numeric sequence), FIELDS (the schema: name, kind, shape, unit, range, default, doc),
// validate(prefix), ==, and a repr that lists every field.
#pragma once

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <mpic/errors.hpp>
#include <mpic/fields.hpp>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "sequence_casters.hpp"

namespace mpic::python {

namespace nb = nanobind;

template <class E>
void bindEnum(nb::module_& m, const char* name, const char* doc) {
  nb::enum_<E> e(m, name, doc);
  for (const auto& entry : enumEntries(E{})) e.value(entry.name, entry.value, entry.doc);
}

/// The kind of a field as the schema names it.
template <class M>
const char* fieldKind() {
  if constexpr (std::is_same_v<M, bool>)
    return "bool";
  else if constexpr (std::is_enum_v<M>)
    return "enum";
  else if constexpr (std::is_integral_v<M>)
    return "int";
  else if constexpr (std::is_floating_point_v<M>)
    return "float";
  else if constexpr (IsEigenMatrix<M>::value)
    return M::ColsAtCompileTime == 1 ? "vector" : "matrix";
  else if constexpr (HasFields<M>::value)
    return "struct";
  else
    return "list";
}

/// A value from Python: numeric sequences become float64 arrays first, so [0.01, inf, inf] is accepted.
template <class M>
M fromPython(nb::handle value, const std::string& field) {
  try {
    return nb::cast<M>(value);
  } catch (const std::exception&) {
    const std::string shown = nb::cast<std::string>(nb::repr(value));
    if constexpr (IsEigenMatrix<M>::value) {
      const std::string shape =
          M::RowsAtCompileTime < 0 ? "any number of" : std::to_string(M::RowsAtCompileTime * M::ColsAtCompileTime);
      detail::fail(field, shown, "must be " + shape + " numbers");
    } else {
      detail::fail(field, shown, std::string("must be of type ") + fieldKind<M>());
    }
  }
}

template <class T>
struct FieldBinder {
  nb::class_<T>& cls;
  template <class M>
  void operator()(const char* name, M T::*member, const Range& range, const char* unit, const char* doc) const {
    std::string text = doc;
    if (*unit) text += std::string(" [") + unit + "]";
    if ((std::is_arithmetic_v<M> && !std::is_same_v<M, bool>) || IsEigenMatrix<M>::value)
      text += "; " + range.describe(std::is_integral_v<M>);
    const std::string field = name;
    cls.def_prop_rw(
        name, [member](T& obj) -> M& { return obj.*member; },
        [member, field](T& obj, nb::handle value) { obj.*member = fromPython<M>(value, field); },
        nb::rv_policy::reference_internal, text.c_str());
  }
};

/// The schema of T: one dict per field.
template <class T>
nb::list fieldSchema() {
  nb::list out;
  const T defaults{};
  T::visitFields([&](const char* name, auto T::*member, const Range& range, const char* unit, const char* doc) {
    using M = std::decay_t<decltype(defaults.*member)>;
    nb::dict f;
    f["name"] = name;
    f["kind"] = fieldKind<M>();
    f["unit"] = unit;
    f["doc"] = doc;
    f["default"] = nb::cast(M(defaults.*member), nb::rv_policy::move);
    if constexpr (IsEigenMatrix<M>::value) {
      constexpr int rows = M::RowsAtCompileTime, cols = M::ColsAtCompileTime;  // -1: any size
      f["shape"] = cols == 1 ? nb::make_tuple(rows) : nb::make_tuple(rows, cols);
    }
    if constexpr (HasFields<M>::value || std::is_enum_v<M>) f["type"] = nb::type<M>();
    if constexpr (IsStdVector<M>::value) f["type"] = nb::type<typename M::value_type>();
    const bool numeric =
        !(HasFields<M>::value || std::is_enum_v<M> || IsStdVector<M>::value || std::is_same_v<M, bool>);
    f["range"] = numeric ? nb::cast(range.describe(std::is_integral_v<M>)) : nb::none();
    f["lo"] = range.lo;
    f["hi"] = range.hi;
    out.append(f);
  });
  return out;
}

template <class T>
nb::class_<T> bindParameters(nb::module_& m, const char* name) {
  using namespace nb::literals;
  nb::class_<T> cls(m, name, T::kDoc);
  cls.def(nb::init<>());
  T::visitFields(FieldBinder<T>{cls});
  cls.def("validate", &T::validate, "prefix"_a = "",
          "throws MpicError naming the first invalid field (prefix.field[i]) and what is allowed");
  cls.def("__eq__", [](const T& a, const T& b) { return a == b; });
  cls.def("__repr__", [name](const T& v) {
    const std::string s = toString(v);
    return std::string(name) + "(" + s.substr(1, s.size() - 2) + ")";
  });
  cls.def("__copy__", [](const T& v) { return T(v); });
  cls.def(
      "__deepcopy__", [](const T& v, nb::handle) { return T(v); }, "memo"_a);
  cls.def_prop_ro_static(
      "FIELDS", [](nb::handle) { return fieldSchema<T>(); },
      "the schema: one dict per field (name, kind, shape, unit, range, default, doc)");
  return cls;
}

}  // namespace mpic::python
