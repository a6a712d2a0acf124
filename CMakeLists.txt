cmake_minimum_required(VERSION 3.25)
project(pbvr LANGUAGES C CXX)   # C: VTK's IOExodus runs FindMPI(C)/FindHDF5 try_compile on .c

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra)

find_package(VTK 9.1 REQUIRED COMPONENTS
  CommonCore CommonDataModel CommonExecutionModel IOXML IOLegacy IOParallelXML IOExodus
  FiltersCore FiltersGeneral FiltersExtraction)
find_package(OpenImageIO 2.4 CONFIG REQUIRED)
foreach(_t OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util)   # Debian exports a missing opencv4 dir
  get_target_property(_inc ${_t} INTERFACE_INCLUDE_DIRECTORIES)
  list(FILTER _inc EXCLUDE REGEX "opencv4")
  set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_inc}")
endforeach()
find_package(OpenCL 3.0 REQUIRED)
find_package(MPI REQUIRED COMPONENTS CXX)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)

# The OpenCL program: GenerateProject.cl with its local headers inlined, embedded as a string.
file(GLOB PBVR_KERNEL_FILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/node/kernels/*)
set(PBVR_KERNEL_CPP ${CMAKE_BINARY_DIR}/generated/KernelSource.cpp)
add_custom_command(OUTPUT ${PBVR_KERNEL_CPP}
  COMMAND ${CMAKE_COMMAND} -DKERNEL_DIR=${CMAKE_SOURCE_DIR}/node/kernels -DOUT=${PBVR_KERNEL_CPP}
          -P ${CMAKE_SOURCE_DIR}/cmake/EmbedKernel.cmake
  DEPENDS ${PBVR_KERNEL_FILES} ${CMAKE_SOURCE_DIR}/cmake/EmbedKernel.cmake
  COMMENT "Embedding OpenCL kernels")

file(GLOB PBVR_NODE_SRC CONFIGURE_DEPENDS node/*.cpp)
add_library(pbvr_node STATIC ${PBVR_NODE_SRC} ${PBVR_KERNEL_CPP})
target_include_directories(pbvr_node PUBLIC ${CMAKE_SOURCE_DIR} ${RANDOM123_INCLUDE_DIR})
target_compile_definitions(pbvr_node PUBLIC CL_HPP_TARGET_OPENCL_VERSION=300 CL_HPP_MINIMUM_OPENCL_VERSION=200
  CL_HPP_ENABLE_EXCEPTIONS RANDOM123_INC="${RANDOM123_INCLUDE_DIR}")
target_link_libraries(pbvr_node PUBLIC ${VTK_LIBRARIES} OpenCL::OpenCL nlohmann_json::nlohmann_json)
vtk_module_autoinit(TARGETS pbvr_node MODULES ${VTK_LIBRARIES})

file(GLOB PBVR_COMPOSITOR_SRC CONFIGURE_DEPENDS compositor/*.cpp)
add_library(pbvr_compositor STATIC ${PBVR_COMPOSITOR_SRC})
target_include_directories(pbvr_compositor PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(pbvr_compositor PUBLIC OpenImageIO::OpenImageIO MPI::MPI_CXX)

file(GLOB PBVR_MPI_SRC CONFIGURE_DEPENDS mpi/*.cpp)
add_executable(pbvr ${PBVR_MPI_SRC})
target_link_libraries(pbvr PRIVATE pbvr_node pbvr_compositor CLI11::CLI11 MPI::MPI_CXX)

enable_testing()
add_subdirectory(tests)

# Google Benchmark micro-benchmarks (scripts/bench-throughput.sh runs them; not part of ctest).
add_executable(pbvr_bench tests/benchmarks/bench_pbvr.cpp)
target_link_libraries(pbvr_bench PRIVATE pbvr_node pbvr_compositor benchmark::benchmark)
