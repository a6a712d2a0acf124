# One GoogleTest binary; every tests/*.cpp is part of it.
file(GLOB PBVR_TEST_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(pbvr_tests ${PBVR_TEST_SRC})
target_link_libraries(pbvr_tests PRIVATE pbvr_library pbvr_internal GTest::gtest_main)
vtk_module_autoinit(TARGETS pbvr_tests MODULES ${VTK_LIBRARIES})
target_compile_definitions(pbvr_tests PRIVATE
  PBVR_BINARY="$<TARGET_FILE:pbvr>"
  PBVR_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  PBVR_SHARED_DIR="${CMAKE_SOURCE_DIR}/../shared"
  MPIEXEC_EXECUTABLE="${MPIEXEC_EXECUTABLE}")
add_dependencies(pbvr_tests pbvr)
include(GoogleTest)
gtest_discover_tests(pbvr_tests DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 300 ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
