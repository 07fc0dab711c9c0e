#pragma once

#include <nanobind/nanobind.h>

namespace mpic::python {
void exposeParameters(nanobind::module_& m);
void exposeRobotModel(nanobind::module_& m);
void exposeImpedance(nanobind::module_& m);
void exposeMpic(nanobind::module_& m);
}  // namespace mpic::python
