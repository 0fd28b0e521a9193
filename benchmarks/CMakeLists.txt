find_package(benchmark REQUIRED)
find_package(fcl REQUIRED)  # peer for the distance benchmark

file(GLOB SSVPLAN_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(source ${SSVPLAN_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ssvplan::kinematics benchmark::benchmark ssvplan_warnings)
  target_compile_definitions(${name} PRIVATE SSVPLAN_DATA_DIR="${PROJECT_SOURCE_DIR}/python/ssvplan/data")
endforeach()
# A fixed number of cycles, for instruction counts under callgrind (count_cycles.cpp says how).
add_executable(count_cycles ${CMAKE_CURRENT_SOURCE_DIR}/count_cycles.cpp)
target_link_libraries(count_cycles PRIVATE ssvplan::kinematics ssvplan_warnings)
target_compile_definitions(count_cycles PRIVATE SSVPLAN_DATA_DIR="${PROJECT_SOURCE_DIR}/python/ssvplan/data")
# The best of many passes of every cycle index: the cycle time without the machine's preemption.
add_executable(cycle_tiers ${CMAKE_CURRENT_SOURCE_DIR}/cycle_tiers.cpp)
target_link_libraries(cycle_tiers PRIVATE ssvplan::kinematics ssvplan_warnings)
target_compile_definitions(cycle_tiers PRIVATE SSVPLAN_DATA_DIR="${PROJECT_SOURCE_DIR}/python/ssvplan/data")
if(TARGET bench_distance)
  target_link_libraries(bench_distance PRIVATE fcl)
endif()

# Ruckig as a peer of the filter, built from the user's own checkout of its source: nothing of it is
# part of this project. Off unless the path is given.
set(SSVPLAN_RUCKIG_SOURCE_DIR "" CACHE PATH
    "Ruckig source tree (github.com/pantor/ruckig); bench_filter then runs Ruckig on the same stream")
if(SSVPLAN_RUCKIG_SOURCE_DIR)
  if(NOT EXISTS "${SSVPLAN_RUCKIG_SOURCE_DIR}/include/ruckig/ruckig.hpp")
    message(FATAL_ERROR "SSVPLAN_RUCKIG_SOURCE_DIR: no include/ruckig/ruckig.hpp in ${SSVPLAN_RUCKIG_SOURCE_DIR}")
  endif()
  # Ruckig's own options, as normal variables of this directory only: no examples, tests or cloud client,
  # and a static library, whatever the rest of the build does.
  set(BUILD_EXAMPLES OFF)
  set(BUILD_TESTS OFF)
  set(BUILD_CLOUD_CLIENT OFF)
  set(BUILD_PYTHON_MODULE OFF)
  set(BUILD_BENCHMARK OFF)
  set(BUILD_SHARED_LIBS OFF)
  set(CMAKE_POLICY_DEFAULT_CMP0077 NEW)
  add_subdirectory(${SSVPLAN_RUCKIG_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/ruckig EXCLUDE_FROM_ALL)
  # Its headers as system headers: their warnings are not ours to fix.
  get_target_property(ruckig_includes ruckig INTERFACE_INCLUDE_DIRECTORIES)
  set_target_properties(ruckig PROPERTIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES "${ruckig_includes}")
  target_link_libraries(bench_filter PRIVATE ruckig::ruckig)
  target_compile_definitions(bench_filter PRIVATE SSVPLAN_HAVE_RUCKIG)
  message(STATUS "ssvplan: bench_filter compares with Ruckig from ${SSVPLAN_RUCKIG_SOURCE_DIR}")
else()
  message(STATUS "ssvplan: SSVPLAN_RUCKIG_SOURCE_DIR not set: bench_filter runs without the Ruckig comparison")
endif()
