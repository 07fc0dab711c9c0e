#pragma once

#include <nanobind/nanobind.h>

#include "sequence_casters.hpp"

namespace mpic::python {
void exposeEnums(nanobind::module_& m);
void exposeParameters(nanobind::module_& m);
void exposeRobotModel(nanobind::module_& m);
void exposeImpedance(nanobind::module_& m);
void exposeMpic(nanobind::module_& m);
void exposeJointMap(nanobind::module_& m);
void exposeAdrc(nanobind::module_& m);
void exposeMomentumObserver(nanobind::module_& m);
void exposeController(nanobind::module_& m);
}  // namespace mpic::python
