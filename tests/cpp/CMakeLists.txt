find_package(GTest REQUIRED)
# Every arm of example-robot-data, for the tests of other arms than the UR5.
get_filename_component(MPIC_ROBOTS_DIR "${MPIC_UR5_URDF}/../../.." ABSOLUTE)
add_executable(mpic_tests
  test_parameters.cpp
  test_impedance.cpp
  test_mpic.cpp
  test_robot_model.cpp
  test_joint_map.cpp
  test_adrc.cpp
  test_controller.cpp
  test_safety.cpp
  test_solver_budget.cpp
  test_dual.cpp
  test_split.cpp
  test_interior_point.cpp
  test_soft_ipm.cpp
  test_limits.cpp
  test_limits_changes.cpp
  test_arms.cpp
  test_stages.cpp
  test_momentum_observer.cpp
  test_wrench_source.cpp
  test_tracking_margin.cpp
  test_contact.cpp
  test_energy_tank.cpp)
target_link_libraries(mpic_tests PRIVATE mpic_core GTest::gtest_main)
# The unit tests of internal parts (the QP backends, the axis interior point) include their headers from src/.
target_include_directories(mpic_tests PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(mpic_tests PRIVATE MPIC_UR5_URDF="${MPIC_UR5_URDF}" MPIC_ROBOTS_DIR="${MPIC_ROBOTS_DIR}")
set_target_properties(mpic_tests PROPERTIES BUILD_RPATH "${MPIC_DEP_LIBDIR}")
include(GoogleTest)
gtest_discover_tests(mpic_tests DISCOVERY_TIMEOUT 60)

# A second build of the core with Eigen's allocation guard compiled in and assertions on (Release
# drops eigen_assert), so that Eigen aborts on any heap allocation inside a guarded region.
mpic_add_core(mpic_core_checked)
target_compile_definitions(mpic_core_checked PUBLIC EIGEN_RUNTIME_NO_MALLOC)
target_compile_options(mpic_core_checked PUBLIC -UNDEBUG)
add_executable(mpic_no_malloc_tests test_no_malloc.cpp)
target_link_libraries(mpic_no_malloc_tests PRIVATE mpic_core_checked GTest::gtest_main)
target_compile_definitions(mpic_no_malloc_tests PRIVATE MPIC_UR5_URDF="${MPIC_UR5_URDF}" MPIC_ROBOTS_DIR="${MPIC_ROBOTS_DIR}")
set_target_properties(mpic_no_malloc_tests PROPERTIES BUILD_RPATH "${MPIC_DEP_LIBDIR}")
gtest_discover_tests(mpic_no_malloc_tests DISCOVERY_TIMEOUT 60)

# The same suite against a third build of the core with AddressSanitizer and UndefinedBehaviorSanitizer:
# any out-of-bounds access, use after free, overflow or misaligned load in the core or the tests aborts.
option(MPIC_SANITIZE "Build the C++ tests a second time under ASan + UBSan" ON)
if(MPIC_SANITIZE)
  set(MPIC_SAN_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  mpic_add_core(mpic_core_sanitized)
  # Eigen picks its allocator by __SANITIZE_ADDRESS__ (handmade aligned blocks under ASan, plain malloc without);
  # the wheels' libpinocchio was built without, so a matrix allocated on one side and freed on the other would
  # be freed wrongly. Pin the scheme the libraries use (glibc x86-64 malloc is 16-byte aligned).
  target_compile_definitions(mpic_core_sanitized PUBLIC EIGEN_MALLOC_ALREADY_ALIGNED=1)
  target_compile_options(mpic_core_sanitized PUBLIC ${MPIC_SAN_FLAGS} -O1 -g)
  target_link_options(mpic_core_sanitized PUBLIC ${MPIC_SAN_FLAGS})
  add_executable(mpic_sanitized_tests test_parameters.cpp test_impedance.cpp test_mpic.cpp test_robot_model.cpp
                                      test_joint_map.cpp
                                      test_adrc.cpp test_controller.cpp test_safety.cpp test_solver_budget.cpp test_dual.cpp test_split.cpp
                                      test_interior_point.cpp test_soft_ipm.cpp test_limits.cpp test_limits_changes.cpp test_arms.cpp test_stages.cpp test_momentum_observer.cpp
                                      test_wrench_source.cpp
  test_tracking_margin.cpp
  test_contact.cpp
  test_energy_tank.cpp)
  target_link_libraries(mpic_sanitized_tests PRIVATE mpic_core_sanitized GTest::gtest_main)
  target_include_directories(mpic_sanitized_tests PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(mpic_sanitized_tests PRIVATE MPIC_UR5_URDF="${MPIC_UR5_URDF}" MPIC_ROBOTS_DIR="${MPIC_ROBOTS_DIR}")
  set_target_properties(mpic_sanitized_tests PROPERTIES BUILD_RPATH "${MPIC_DEP_LIBDIR}")
  # One ctest entry for the whole sanitized suite (the plain build lists the cases one by one).
  add_test(NAME sanitized_suite COMMAND mpic_sanitized_tests)
  set_tests_properties(sanitized_suite PROPERTIES ENVIRONMENT "UBSAN_OPTIONS=print_stacktrace=1" TIMEOUT 900)
endif()

# The installed C++ package: install it, build examples/02_control_loop.cpp against the prefix alone, run it.
if(TARGET mpic)
  add_test(NAME installed_package
           COMMAND "${CMAKE_COMMAND}" "-DBUILD_DIR=${CMAKE_BINARY_DIR}" "-DPREFIX=${CMAKE_BINARY_DIR}/installed"
                   "-DSOURCE_DIR=${CMAKE_SOURCE_DIR}" "-DEIGEN3_DIR=${Eigen3_DIR}" "-DURDF=${MPIC_UR5_URDF}"
                   "-DGENERATOR=${CMAKE_GENERATOR}" -P "${CMAKE_CURRENT_SOURCE_DIR}/installed_package.cmake")
  set_tests_properties(installed_package PROPERTIES TIMEOUT 600)
endif()
