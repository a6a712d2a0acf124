# libFuzzer targets (clang-15 -fsanitize=fuzzer,address), a project of its own built by
# scripts/fuzz.sh against the main build's libpbvr: the code under test is compiled here again,
# instrumented (its definitions take precedence over libpbvr's), the rest comes from libpbvr.
#   fuzz_scene: the scene parser (pbvr::ParseFrameSettings) on arbitrary bytes.
#   fuzz_mesh: the mesh validation and conversion (pbvr::ConvertGrid) of small in-memory grids
#              built from the bytes (points, NaN/Inf, cell types, connectivity, ids, field).
cmake_minimum_required(VERSION 3.20)
project(pbvr_fuzz LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
set(PBVR_SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}/.." CACHE PATH "pbvr sources")
set(PBVR_BUILD_DIR "${PBVR_SOURCE_DIR}/build" CACHE PATH "the main build (libpbvr.so)")
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel IOXML IOLegacy)
find_package(nlohmann_json REQUIRED)
find_package(MPI REQUIRED COMPONENTS C CXX)
find_library(PBVR_LIB pbvr PATHS "${PBVR_BUILD_DIR}" NO_DEFAULT_PATH REQUIRED)

set(FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1)
function(pbvr_fuzz_target name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${PBVR_SOURCE_DIR} ${PBVR_SOURCE_DIR}/include)
  target_compile_options(${name} PRIVATE ${FUZZ_FLAGS})
  target_link_options(${name} PRIVATE ${FUZZ_FLAGS} -Wl,-rpath,${PBVR_BUILD_DIR})
  target_link_libraries(${name} PRIVATE ${PBVR_LIB} ${VTK_LIBRARIES} nlohmann_json::nlohmann_json MPI::MPI_CXX)
endfunction()

pbvr_fuzz_target(fuzz_scene fuzz_scene.cpp ${PBVR_SOURCE_DIR}/node/scene/Scene.cpp
                 ${PBVR_SOURCE_DIR}/node/model/TransferFunction.cpp)
pbvr_fuzz_target(fuzz_mesh fuzz_mesh.cpp ${PBVR_SOURCE_DIR}/node/mesh/CellConversion.cpp
                 ${PBVR_SOURCE_DIR}/node/mesh/GridArrays.cpp)
