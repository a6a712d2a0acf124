# The in-situ examples. Built on their own against an installed pbvr:
#   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=/path/to/prefix && cmake --build build-examples
# or inside pbvr's build with -DPBVR_BUILD_EXAMPLES=ON.
cmake_minimum_required(VERSION 3.20)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(pbvr_examples LANGUAGES C CXX)
  find_package(pbvr 0.10 REQUIRED)
endif()

add_executable(insitu_heat insitu_heat.cpp)
target_compile_features(insitu_heat PRIVATE cxx_std_17)
target_link_libraries(insitu_heat PRIVATE pbvr::pbvr)

add_executable(insitu_heat_c insitu_heat_c.c)
target_link_libraries(insitu_heat_c PRIVATE pbvr::pbvr m)
