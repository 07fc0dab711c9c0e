// nanobind's Eigen casters take arrays only; users write [0.01, inf, inf]. The casters below, for the Eigen
// types of the API, also take any list or tuple of numbers (through numpy.asarray, float64), for every
// argument and every property setter; they hand out the same writable views as nanobind's own (returns by
// reference_internal are views onto the C++ object, returns by value are copies). Included by every
// binding file through expose.hpp, before any binding is defined.
#pragma once

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>

#include <Eigen/Core>
#include <mpic/robot_model.hpp>
#include <utility>

namespace nanobind::detail {

/// from_cpp of the casters below: returns by reference are writable views (View) onto the C++ object, as
/// nanobind's own; returns by value are copies, converted to Copy and handed to the Base caster.
template <class T, class View, class Copy, class Base, typename T2>
handle eigenFromCpp(T2&& v, rv_policy policy, cleanup_list* cleanup) noexcept {
  policy = infer_policy<T2>(policy);
  const T* p;
  if constexpr (std::is_pointer_v<std::remove_reference_t<T2>>)
    p = v;
  else
    p = &v;
  if (!p) return none().release();
  if (policy == rv_policy::reference || policy == rv_policy::reference_internal ||
      policy == rv_policy::automatic_reference) {
    const View view(const_cast<typename T::Scalar*>(p->data()), p->rows(), p->cols());
    return make_caster<View>::from_cpp(view, policy, cleanup);
  }
  return Base::from_cpp(Copy(*p), rv_policy::move, cleanup);
}

template <class T>
struct sequence_eigen_caster {
  using Scalar = typename T::Scalar;
  // The same matrix type without alignment: a distinct type, so nanobind's own caster serves it.
  using Unaligned = Eigen::Matrix<Scalar, T::RowsAtCompileTime, T::ColsAtCompileTime, T::Options | Eigen::DontAlign,
                                  T::MaxRowsAtCompileTime, T::MaxColsAtCompileTime>;
  using Base = make_caster<Unaligned>;
  using View = Eigen::Map<T>;
  NB_TYPE_CASTER(T, Base::Name)

  bool from_python(handle src, uint32_t flags, cleanup_list* cleanup) noexcept {
    Base base;
    if (!base.from_python(src, flags, cleanup)) {
      if (!(flags & (uint32_t)cast_flags::convert) || !(PyList_Check(src.ptr()) || PyTuple_Check(src.ptr())))
        return false;
      PyObject* numpy = PyImport_ImportModule("numpy");
      PyObject* array = numpy ? PyObject_CallMethod(numpy, "asarray", "Os", src.ptr(), "float64") : nullptr;
      Py_XDECREF(numpy);
      if (!array) {
        PyErr_Clear();
        return false;
      }
      const bool ok = base.from_python(handle(array), flags, cleanup);
      Py_DECREF(array);
      if (!ok) return false;
    }
    value = base.value;
    return true;
  }

  template <typename T2>
  static handle from_cpp(T2&& v, rv_policy policy, cleanup_list* cleanup) noexcept {
    return eigenFromCpp<T, View, Unaligned, Base>(std::forward<T2>(v), policy, cleanup);
  }
};

/// The joint-space types hold at most kMaxJoints entries in place: a longer array must be refused before it is
/// copied (nanobind's own caster would copy it past the storage). Converted through the dynamic-size caster above.
template <class T, class Plain>
struct bounded_eigen_caster {
  using Scalar = typename T::Scalar;
  using Base = make_caster<Plain>;
  NB_TYPE_CASTER(T, Base::Name)

  bool from_python(handle src, uint32_t flags, cleanup_list* cleanup) noexcept {
    Base base;
    if (!base.from_python(src, flags, cleanup)) return false;
    const Plain& v = base.value;
    if (v.rows() > T::MaxRowsAtCompileTime || v.cols() > T::MaxColsAtCompileTime) return false;
    if (T::RowsAtCompileTime != Eigen::Dynamic && v.rows() != T::RowsAtCompileTime) return false;
    value = v;
    return true;
  }

  template <typename T2>
  static handle from_cpp(T2&& v, rv_policy policy, cleanup_list* cleanup) noexcept {
    return eigenFromCpp<T, Eigen::Map<Plain>, Plain, Base>(std::forward<T2>(v), policy, cleanup);
  }
};

template <>
struct type_caster<Eigen::Vector3d> : sequence_eigen_caster<Eigen::Vector3d> {};
template <>
struct type_caster<Eigen::Matrix<double, 6, 1>> : sequence_eigen_caster<Eigen::Matrix<double, 6, 1>> {};
template <>
struct type_caster<Eigen::Matrix3d> : sequence_eigen_caster<Eigen::Matrix3d> {};
template <>
struct type_caster<Eigen::Matrix<double, 6, 6>> : sequence_eigen_caster<Eigen::Matrix<double, 6, 6>> {};
template <>
struct type_caster<Eigen::VectorXd> : sequence_eigen_caster<Eigen::VectorXd> {};
template <>
struct type_caster<Eigen::Matrix3Xd> : sequence_eigen_caster<Eigen::Matrix3Xd> {};
template <>
struct type_caster<Eigen::MatrixXd> : sequence_eigen_caster<Eigen::MatrixXd> {};
template <>
struct type_caster<Eigen::Matrix<double, 6, Eigen::Dynamic>>
    : sequence_eigen_caster<Eigen::Matrix<double, 6, Eigen::Dynamic>> {};
template <>
struct type_caster<mpic::VectorJ> : bounded_eigen_caster<mpic::VectorJ, Eigen::VectorXd> {};
template <>
struct type_caster<mpic::MatrixJ> : bounded_eigen_caster<mpic::MatrixJ, Eigen::MatrixXd> {};
template <>
struct type_caster<mpic::Matrix6J> : bounded_eigen_caster<mpic::Matrix6J, Eigen::Matrix<double, 6, Eigen::Dynamic>> {};

}  // namespace nanobind::detail
