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

# The public APIs under mpirun (tests/test_library.cpp): a simulation-like driver over a .vtu's arrays.
add_executable(pbvr_api_driver api/api_driver.cpp)
target_link_libraries(pbvr_api_driver PRIVATE pbvr::pbvr ${VTK_LIBRARIES} OpenCL::OpenCL)
vtk_module_autoinit(TARGETS pbvr_api_driver MODULES ${VTK_LIBRARIES})
target_compile_definitions(pbvr_tests PRIVATE PBVR_API_DRIVER="$<TARGET_FILE:pbvr_api_driver>")
add_dependencies(pbvr_tests pbvr_api_driver)

# The installed package from an unrelated project: install to a temporary prefix, configure and
# build examples/ with find_package(pbvr), run both examples on 2 ranks at a tiny size.
add_test(NAME Package.InstalledExamplesBuildAndRun
  COMMAND bash ${CMAKE_SOURCE_DIR}/tests/package/check-installed-examples.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(Package.InstalledExamplesBuildAndRun PROPERTIES TIMEOUT 600 ENVIRONMENT
  "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1;POCL_MAX_PTHREAD_COUNT=1")

# The HTTP service (docs/service.md) on 2 ranks, loopback only: 200 sequential and 8 concurrent
# clients with bad requests mixed in, images byte-equal to the stdin serve's, RSS, 503, cancelled
# streams, SIGTERM (tests/service/test_http_service.py).
add_test(NAME Service.HttpUnderLoad
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/service/test_http_service.py $<TARGET_FILE:pbvr>
          ${MPIEXEC_EXECUTABLE} 2 ${CMAKE_SOURCE_DIR})
set_tests_properties(Service.HttpUnderLoad PROPERTIES TIMEOUT 600 ENVIRONMENT "POCL_MAX_PTHREAD_COUNT=1")

# The browser viewer in headless chromium through puppeteer-core (tests/browser/viewer_test.mjs):
# orbit, an opacity edit, the converged image against `pbvr render`. Skipped (77) without node,
# chromium or puppeteer-core in PBVR_NPM_DIR (scripts/setup.sh installs them).
set(PBVR_NPM_DIR "$ENV{HOME}/.cache/pbvr-npm" CACHE PATH "where scripts/setup.sh installs puppeteer-core")
add_test(NAME Service.ViewerInChromium
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/browser/run-viewer-test.sh $<TARGET_FILE:pbvr> ${CMAKE_SOURCE_DIR} ${PBVR_NPM_DIR})
set_tests_properties(Service.ViewerInChromium PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77 ENVIRONMENT "POCL_MAX_PTHREAD_COUNT=1")

# Progressive frames of the C++ API (Render with ProgressiveOptions) on 2 ranks: the final image,
# the running averages and a frame stopped by its callback against plain frames of the same passes.
add_executable(pbvr_progressive_driver api/progressive_driver.cpp)
target_link_libraries(pbvr_progressive_driver PRIVATE pbvr::pbvr)
add_test(NAME Library.ProgressiveFrames
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/with-session-dir.sh
          ${MPIEXEC_EXECUTABLE} --oversubscribe --bind-to none -np 2 $<TARGET_FILE:pbvr_progressive_driver> 40)
set_tests_properties(Library.ProgressiveFrames PROPERTIES TIMEOUT 300 ENVIRONMENT
  "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;POCL_MAX_PTHREAD_COUNT=1")
# The stress suite (tests/stress/): hostile and extreme inputs held to the contract (image, or
# error and exit code), seconds in CI; PBVR_STRESS_LONG=1 for the long mode. Table: build/stress/.
add_test(NAME Stress.Contract COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tests/stress/run_stress.py
         --pbvr $<TARGET_FILE:pbvr> --out ${CMAKE_BINARY_DIR}/stress)
set_tests_properties(Stress.Contract PROPERTIES TIMEOUT 1800 LABELS stress)
# A short libFuzzer run of fuzz/ (scripts/fuzz.sh; the long run: scripts/fuzz.sh alone); skipped
# where clang-15 or libFuzzer is absent.
add_test(NAME Fuzz.Short COMMAND ${CMAKE_SOURCE_DIR}/scripts/fuzz.sh --seconds 12 --out ${CMAKE_BINARY_DIR}/fuzz-short)
set_tests_properties(Fuzz.Short PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 LABELS fuzz)
# Repeated frames of one renderer against fresh renderers (tests/test_repeated_frames.cpp runs it
# under mpirun, hex and tet, 1 and 2 ranks).
add_executable(pbvr_repeat_driver api/repeat_driver.cpp)
target_link_libraries(pbvr_repeat_driver PRIVATE pbvr::pbvr)
target_compile_definitions(pbvr_tests PRIVATE PBVR_REPEAT_DRIVER="$<TARGET_FILE:pbvr_repeat_driver>")
add_dependencies(pbvr_tests pbvr_repeat_driver)
