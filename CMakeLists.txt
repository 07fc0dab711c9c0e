cmake_minimum_required(VERSION 3.18)
project(mpic VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(MPIC_BUILD_PYTHON "Build the nanobind Python module" ON)
option(MPIC_BUILD_TESTS "Build the GoogleTest suite and the C++ examples" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# Dependencies come from the PyPI wheels: their headers and CMake configs live under the cmeel prefix
# of the Python environment that builds us.
find_package(Python 3.9 COMPONENTS Interpreter REQUIRED)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
          "import cmeel, pathlib; print(pathlib.Path(cmeel.__file__).resolve().parent.parent / 'cmeel.prefix')"
  OUTPUT_VARIABLE MPIC_PY_CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _cmeel_rc)
if(_cmeel_rc EQUAL 0)
  list(APPEND CMAKE_PREFIX_PATH "${MPIC_PY_CMEEL_PREFIX}")
endif()
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(pinocchio REQUIRED)
find_package(qpOASES REQUIRED)
find_package(eiquadprog REQUIRED)

set(MPIC_CORE_SOURCES_REL
  src/errors.cpp
  src/fields.cpp
  src/parameters.cpp
  src/robot_model.cpp
  src/impedance.cpp
  src/mpic.cpp
  src/mpic_condensed.cpp
  src/mpic_rows.cpp
  src/mpic_margins.cpp
  src/mpic_environment.cpp
  src/contact_estimator.cpp
  src/energy_tank.cpp
  src/mpic_split.cpp
  src/mpic_soft.cpp
  src/mpic_ramp.cpp
  src/joint_map.cpp
  src/adrc.cpp
  src/iso15066.cpp
  src/wrench_path.cpp
  src/momentum_observer.cpp
  src/input_guard.cpp
  src/limit_composer.cpp
  src/tracking_margin.cpp
  src/cartesian_stage.cpp
  src/command_governor.cpp
  src/fault_supervisor.cpp
  src/controller_parameters.cpp
  src/controller_io.cpp
  src/controller.cpp
  src/log.cpp
  src/qp_qpoases.cpp
  src/qp_dual.cpp
  src/qp_dual_setup.cpp
  src/axis_ipm.cpp
  src/soft_ipm.cpp
  src/soft_ipm_polish.cpp
  src/qp_eiquadprog.cpp)
list(TRANSFORM MPIC_CORE_SOURCES_REL PREPEND "${CMAKE_CURRENT_SOURCE_DIR}/" OUTPUT_VARIABLE MPIC_CORE_SOURCES)
set(MPIC_SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")

# What every build of the core links and exposes (Eigen is its only public dependency).
function(mpic_core_links name)
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${MPIC_SOURCE_DIR}/include>)
  target_link_libraries(${name}
    PUBLIC Eigen3::Eigen
    PRIVATE pinocchio::pinocchio_parsers ${qpOASES_LIBRARY} eiquadprog::eiquadprog)
endfunction()

# A variant of the core, compiled with the flags its users add (allocation guard, sanitizers).
function(mpic_add_core name)
  add_library(${name} STATIC ${MPIC_CORE_SOURCES})
  target_include_directories(${name} PRIVATE ${qpOASES_INCLUDE_DIR})
  target_compile_options(${name} PRIVATE -Wall -Wextra)
  mpic_core_links(${name})
endfunction()

# The core as shipped, compiled once: the static library the tests, the examples and the Python module link,
# and the shared library of the installed C++ package below.
add_library(mpic_objects OBJECT ${MPIC_CORE_SOURCES})
target_include_directories(mpic_objects PRIVATE ${qpOASES_INCLUDE_DIR})
target_compile_options(mpic_objects PRIVATE -Wall -Wextra)
mpic_core_links(mpic_objects)
add_library(mpic_core STATIC $<TARGET_OBJECTS:mpic_objects>)
mpic_core_links(mpic_core)

# Shared libraries of the wheels live in the cmeel prefix's lib/.
set(MPIC_DEP_LIBDIR "${qpOASES_LIBRARY_DIR}")
get_filename_component(MPIC_CMEEL_PREFIX "${qpOASES_LIBRARY_DIR}/.." ABSOLUTE)
set(MPIC_UR5_URDF "${MPIC_CMEEL_PREFIX}/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
    CACHE FILEPATH "UR5 URDF used by the C++ tests and examples")

if(MPIC_BUILD_PYTHON)
  find_package(Python 3.9 COMPONENTS Interpreter Development.Module REQUIRED)
  execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
  find_package(nanobind CONFIG REQUIRED)
  nanobind_add_module(_core NB_STATIC
    bindings/python/module.cpp
    bindings/python/expose_parameters.cpp
    bindings/python/expose_robot_model.cpp
    bindings/python/expose_impedance.cpp
    bindings/python/expose_mpic.cpp
    bindings/python/expose_joint_map.cpp
    bindings/python/expose_adrc.cpp
    bindings/python/expose_momentum_observer.cpp
    bindings/python/expose_controller.cpp)
  target_link_libraries(_core PRIVATE mpic_core)
  # Installed as site-packages/mpic/_core*.so next to site-packages/cmeel.prefix/lib.
  set_target_properties(_core PROPERTIES
    INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib;${MPIC_DEP_LIBDIR}"
    BUILD_WITH_INSTALL_RPATH ON)
  install(TARGETS _core LIBRARY DESTINATION mpic)
  # Type stubs generated from the bindings (and so from the field tables), never written by hand.
  nanobind_add_stub(_core_stub MODULE _core OUTPUT _core.pyi MARKER_FILE py.typed
                    PYTHON_PATH $<TARGET_FILE_DIR:_core> DEPENDS _core)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/_core.pyi ${CMAKE_CURRENT_BINARY_DIR}/py.typed DESTINATION mpic)
endif()

# The installable C++ package (not part of the Python wheel): libmpic.so from the same objects as mpic_core,
# the headers and a CMake package, so that find_package(mpic) gives mpic::mpic to any C++ loop (ros2_control).
# The dependencies' shared libraries stay in the Python environment's cmeel prefix: libmpic.so finds them by RPATH.
option(MPIC_INSTALL_CXX "Build and install the C++ package (libmpic, headers, CMake config)" ${MPIC_BUILD_TESTS})
if(MPIC_INSTALL_CXX AND NOT MPIC_BUILD_PYTHON)
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  add_library(mpic SHARED $<TARGET_OBJECTS:mpic_objects>)
  mpic_core_links(mpic)
  target_include_directories(mpic PUBLIC $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(mpic PUBLIC cxx_std_17)
  set_target_properties(mpic PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
                                        INSTALL_RPATH "${MPIC_DEP_LIBDIR}" EXPORT_NAME mpic)
  install(TARGETS mpic EXPORT mpicTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY include/mpic DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  set(MPIC_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/mpic)
  install(EXPORT mpicTargets NAMESPACE mpic:: DESTINATION ${MPIC_CMAKE_DIR})
  configure_package_config_file(cmake/mpicConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/mpicConfig.cmake
                                INSTALL_DESTINATION ${MPIC_CMAKE_DIR})
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/mpicConfigVersion.cmake
                                   COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/mpicConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/mpicConfigVersion.cmake
          DESTINATION ${MPIC_CMAKE_DIR})
endif()

if(MPIC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
  add_subdirectory(examples)
endif()
