#include <mpic/errors.hpp>

#include "expose.hpp"

namespace nb = nanobind;

NB_MODULE(_core, m) {
  nb::set_leak_warnings(false);  // the Python layer wraps methods; interpreter exit order is not ours
  m.doc() = "mpic: model predictive impedance control with ADRC (C++ core)";
  nb::exception<mpic::MpicError>(m, "MpicError", PyExc_ValueError);
  mpic::python::exposeEnums(m);
  mpic::python::exposeParameters(m);
  mpic::python::exposeRobotModel(m);
  mpic::python::exposeImpedance(m);
  mpic::python::exposeMpic(m);
  mpic::python::exposeJointMap(m);
  mpic::python::exposeAdrc(m);
  mpic::python::exposeMomentumObserver(m);
  mpic::python::exposeController(m);
}
