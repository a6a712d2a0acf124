cmake_minimum_required(VERSION 3.25)
# C: VTK's IOExodus runs FindMPI(C)/FindHDF5 try_compile on .c; the C API and its example.
project(pbvr VERSION 0.10.0 LANGUAGES C CXX
        DESCRIPTION "Sort-free particle-based volume rendering of distributed unstructured meshes")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra)

option(PBVR_BUILD_CLI "Build the pbvr command line (needs CLI11)" ON)
option(PBVR_BUILD_TESTS "Build the tests and benchmarks (needs GoogleTest and Google Benchmark)" ON)
option(PBVR_BUILD_EXAMPLES "Build the in-situ examples against the build tree" OFF)
option(PBVR_BUILD_FORTRAN "Build the Fortran interface module and example (needs a Fortran compiler)" OFF)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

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
find_package(MPI REQUIRED COMPONENTS C CXX)
find_package(nlohmann_json 3.11 REQUIRED)
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)

# The OpenCL program: GenerateProject.cl with its local headers inlined, embedded as a string.
set(PBVR_KERNEL_DIR ${CMAKE_SOURCE_DIR}/node/device/kernels)
file(GLOB PBVR_KERNEL_FILES CONFIGURE_DEPENDS ${PBVR_KERNEL_DIR}/*)
set(PBVR_KERNEL_CPP ${CMAKE_BINARY_DIR}/generated/KernelSource.cpp)
add_custom_command(OUTPUT ${PBVR_KERNEL_CPP}
  COMMAND ${CMAKE_COMMAND} -DKERNEL_DIR=${PBVR_KERNEL_DIR} -DOUT=${PBVR_KERNEL_CPP}
          -P ${CMAKE_SOURCE_DIR}/cmake/EmbedKernel.cmake
  DEPENDS ${PBVR_KERNEL_FILES} ${CMAKE_SOURCE_DIR}/cmake/EmbedKernel.cmake
  COMMENT "Embedding OpenCL kernels")

# The built-in colour-map presets (share/pbvr/presets, ParaView's values), embedded as JSON strings.
set(PBVR_PRESET_DIR ${CMAKE_SOURCE_DIR}/share/pbvr/presets)
file(GLOB PBVR_PRESET_FILES CONFIGURE_DEPENDS ${PBVR_PRESET_DIR}/*.json)
set(PBVR_PRESET_CPP ${CMAKE_BINARY_DIR}/generated/PresetData.cpp)
add_custom_command(OUTPUT ${PBVR_PRESET_CPP}
  COMMAND ${CMAKE_COMMAND} -DPRESET_DIR=${PBVR_PRESET_DIR} -DOUT=${PBVR_PRESET_CPP}
          -P ${CMAKE_SOURCE_DIR}/cmake/EmbedPresets.cmake
  DEPENDS ${PBVR_PRESET_FILES} ${CMAKE_SOURCE_DIR}/cmake/EmbedPresets.cmake
  COMMENT "Embedding colour-map presets")

# What the library's own sources, its tests and the command line need to compile against the
# internal headers (never installed or exported).
add_library(pbvr_internal INTERFACE)
target_include_directories(pbvr_internal INTERFACE ${CMAKE_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/include ${RANDOM123_INCLUDE_DIR})
target_compile_definitions(pbvr_internal INTERFACE CL_HPP_TARGET_OPENCL_VERSION=300 CL_HPP_MINIMUM_OPENCL_VERSION=200
  CL_HPP_ENABLE_EXCEPTIONS RANDOM123_INC="${RANDOM123_INCLUDE_DIR}" PBVR_VERSION="${PROJECT_VERSION}")
target_link_libraries(pbvr_internal INTERFACE ${VTK_LIBRARIES} OpenCL::OpenCL OpenImageIO::OpenImageIO
  nlohmann_json::nlohmann_json MPI::MPI_CXX)

# libpbvr: the whole renderer (scene -> partition -> particles -> composite -> average), with the
# C++ API (include/pbvr/pbvr.hpp) and the C API (include/pbvr/pbvr.h).
file(GLOB_RECURSE PBVR_LIB_SRC CONFIGURE_DEPENDS common/*.cpp node/*.cpp compositor/*.cpp mpi/*.cpp)
add_library(pbvr_library SHARED ${PBVR_LIB_SRC} ${PBVR_KERNEL_CPP} ${PBVR_PRESET_CPP})
add_library(pbvr::pbvr ALIAS pbvr_library)
set_target_properties(pbvr_library PROPERTIES OUTPUT_NAME pbvr EXPORT_NAME pbvr
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(pbvr_library PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(pbvr_library PRIVATE pbvr_internal PUBLIC MPI::MPI_C)
# The API takes an MPI_Comm, so its users need MPI's C interface only; the removed MPI-2 C++
# bindings that <mpi.h> would pull in (and their library) are skipped.
target_compile_definitions(pbvr_library INTERFACE OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
target_compile_features(pbvr_library PUBLIC cxx_std_17)
vtk_module_autoinit(TARGETS pbvr_library MODULES ${VTK_LIBRARIES})
# The opacity's ray lanes (node/opacity/ProjectedOpacity.cpp): square roots of positive numbers,
# vectorised only without errno (no result changes).
set_source_files_properties(node/opacity/ProjectedOpacity.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno")

if(PBVR_BUILD_CLI)
  find_package(CLI11 REQUIRED)
  file(GLOB PBVR_CLI_SRC CONFIGURE_DEPENDS cli/*.cpp)
  # The HTTP service (cli/HttpServer.cpp) and its browser viewer, embedded (cmake/EmbedViewer.cmake).
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
  file(GLOB PBVR_VIEWER_FILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/cli/viewer/*)
  set(PBVR_VIEWER_CPP ${CMAKE_BINARY_DIR}/generated/ViewerAssets.cpp)
  add_custom_command(OUTPUT ${PBVR_VIEWER_CPP}
    COMMAND ${CMAKE_COMMAND} -DVIEWER_DIR=${CMAKE_SOURCE_DIR}/cli/viewer -DOUT=${PBVR_VIEWER_CPP}
            -P ${CMAKE_SOURCE_DIR}/cmake/EmbedViewer.cmake
    DEPENDS ${PBVR_VIEWER_FILES} ${CMAKE_SOURCE_DIR}/cmake/EmbedViewer.cmake
    COMMENT "Embedding the browser viewer")
  add_executable(pbvr ${PBVR_CLI_SRC} ${PBVR_VIEWER_CPP})
  target_link_libraries(pbvr PRIVATE pbvr_library pbvr_internal CLI11::CLI11 PkgConfig::HTTPLIB)
  set_target_properties(pbvr PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
  install(TARGETS pbvr RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

# The installed package: headers, libpbvr, and lib/cmake/pbvr for find_package(pbvr).
install(TARGETS pbvr_library EXPORT pbvrTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/pbvr DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h*")
set(PBVR_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/pbvr)
install(EXPORT pbvrTargets NAMESPACE pbvr:: DESTINATION ${PBVR_CMAKE_DIR})
export(EXPORT pbvrTargets NAMESPACE pbvr:: FILE ${CMAKE_BINARY_DIR}/pbvrTargets.cmake)  # find_package(pbvr) from the build tree too
configure_package_config_file(cmake/pbvrConfig.cmake.in ${CMAKE_BINARY_DIR}/pbvrConfig.cmake
  INSTALL_DESTINATION ${PBVR_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/pbvrConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/pbvrConfig.cmake ${CMAKE_BINARY_DIR}/pbvrConfigVersion.cmake
  DESTINATION ${PBVR_CMAKE_DIR})
install(FILES fortran/pbvr.f90 fortran/insitu_fortran.f90 DESTINATION ${CMAKE_INSTALL_DATADIR}/pbvr/fortran)
install(DIRECTORY share/pbvr/presets DESTINATION ${CMAKE_INSTALL_DATADIR}/pbvr)

if(PBVR_BUILD_FORTRAN)
  enable_language(Fortran)
  find_package(MPI REQUIRED COMPONENTS Fortran)
  add_subdirectory(fortran)
endif()

if(PBVR_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

if(PBVR_BUILD_TESTS)
  find_package(GTest REQUIRED)
  find_package(benchmark REQUIRED)
  enable_testing()
  add_subdirectory(tests)
  # Google Benchmark micro-benchmarks (scripts/bench-throughput.sh runs them; not part of ctest).
  add_executable(pbvr_bench tests/benchmarks/bench_pbvr.cpp)
  target_link_libraries(pbvr_bench PRIVATE pbvr_library pbvr_internal benchmark::benchmark)
endif()
