add_executable(01_mpic_step 01_mpic_step.cpp)
target_link_libraries(01_mpic_step PRIVATE mpic_core)
set_target_properties(01_mpic_step PROPERTIES BUILD_RPATH "${MPIC_DEP_LIBDIR}")
add_test(NAME example_01_mpic_step COMMAND 01_mpic_step "${MPIC_UR5_URDF}")
