cmake_minimum_required(VERSION 3.20)
project(ssvplan VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Real-time collision avoidance between manipulators sharing a workspace")

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

option(SSVPLAN_BUILD_TESTS "Build the C++ tests (GoogleTest, ctest)" OFF)
option(SSVPLAN_BUILD_PYTHON "Build the Python extension module ssvplan._core" OFF)
option(SSVPLAN_BUILD_BENCHMARKS "Build the Google Benchmark binaries (with FCL as a peer)" OFF)
option(SSVPLAN_BUILD_EXAMPLES "Build the C++ examples in examples/" OFF)
option(SSVPLAN_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SSVPLAN_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
option(SSVPLAN_INSTALL "Generate the install and package-config rules" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(orocos_kdl REQUIRED)
find_package(urdfdom REQUIRED)
find_package(tomlplusplus 3 REQUIRED)
# OMPL (optional): the coordination layer's composite-space strategy (coordination_strategy "ompl" and
# "best"). Only cpp/src/planner/coordination_ompl.cpp sees it; no public header includes it.
find_package(ompl QUIET)
set(SSVPLAN_OMPL_DEFAULT OFF)
if(ompl_FOUND OR OMPL_FOUND)
  set(SSVPLAN_OMPL_DEFAULT ON)
endif()
option(SSVPLAN_WITH_OMPL "Build the coordination layer's OMPL strategy (needs OMPL, Debian libompl-dev)"
       ${SSVPLAN_OMPL_DEFAULT})
if(SSVPLAN_WITH_OMPL AND NOT (ompl_FOUND OR OMPL_FOUND))
  message(FATAL_ERROR "SSVPLAN_WITH_OMPL=ON but OMPL was not found (install libompl-dev, or set SSVPLAN_WITH_OMPL=OFF)")
endif()
message(STATUS "ssvplan: OMPL strategy of the coordination layer: ${SSVPLAN_WITH_OMPL}")

# Warnings and sanitizers apply to our own targets only, never to consumers.
add_library(ssvplan_warnings INTERFACE)
target_compile_options(ssvplan_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang,AppleClang>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion>
  $<$<AND:$<BOOL:${SSVPLAN_WARNINGS_AS_ERRORS}>,$<CXX_COMPILER_ID:GNU,Clang,AppleClang>>:-Werror>)
if(SSVPLAN_SANITIZE)
  target_compile_options(ssvplan_warnings INTERFACE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(ssvplan_warnings INTERFACE -fsanitize=address,undefined)
endif()

# ssvplan::core: the header-only real-time core (geometry, filter, planning rules). Eigen only.
add_library(ssvplan_core INTERFACE)
add_library(ssvplan::core ALIAS ssvplan_core)
set_target_properties(ssvplan_core PROPERTIES EXPORT_NAME core)
target_include_directories(ssvplan_core INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(ssvplan_core INTERFACE Eigen3::Eigen)
target_compile_features(ssvplan_core INTERFACE cxx_std_17)

# ssvplan::kinematics: URDF loading (urdfdom), KDL chains, capsule files (toml++). Setup code is here;
# KDL and urdfdom stay private so no KDL type reaches a public header.
add_library(ssvplan_kinematics
  cpp/src/version.cpp
  cpp/src/robot_model.cpp
  cpp/src/opw_from_chain.cpp
  cpp/src/planner/setup.cpp
  cpp/src/planner/sensing.cpp
  cpp/src/planner/ssv_rule.cpp
  cpp/src/planner/baselines.cpp
  cpp/src/planner/guard.cpp
  cpp/src/planner/goal_blocking.cpp
  cpp/src/planner/deadlock.cpp
  cpp/src/planner/tracking.cpp
  cpp/src/planner/live.cpp
  cpp/src/planner/cycle.cpp
  cpp/src/planner/cell_setup.cpp
  cpp/src/planner/program.cpp
  cpp/src/planner/interlock.cpp
  cpp/src/planner/target_clearance.cpp
  cpp/src/planner/cell_cycle.cpp
  cpp/src/planner/coordination.cpp
  cpp/src/planner/coordination_ompl.cpp
  cpp/src/urdf_chain.cpp
)
add_library(ssvplan::kinematics ALIAS ssvplan_kinematics)
set_target_properties(ssvplan_kinematics PROPERTIES EXPORT_NAME kinematics OUTPUT_NAME ssvplan_kinematics)
find_package(Threads REQUIRED)  # the coordination layer's worker thread
target_link_libraries(ssvplan_kinematics
  PUBLIC ssvplan_core Threads::Threads
  PRIVATE ${orocos_kdl_LIBRARIES} urdfdom::urdfdom_model tomlplusplus::tomlplusplus
          $<BUILD_INTERFACE:ssvplan_warnings>)
target_include_directories(ssvplan_kinematics PRIVATE ${orocos_kdl_INCLUDE_DIRS})
target_compile_definitions(ssvplan_kinematics PRIVATE SSVPLAN_VERSION_STRING="${PROJECT_VERSION}")
if(SSVPLAN_WITH_OMPL)
  # libompl.so alone (by path, so that the exported static target links it too): it carries its own
  # boost and ODE dependencies. Debian's OMPL_LIBRARIES also names the unversioned boost .so files, which
  # only the -dev packages of boost's libraries install. The headers are compile-only and private.
  find_library(SSVPLAN_OMPL_LIBRARY NAMES ompl PATHS ${OMPL_LIBRARY_DIRS} NO_DEFAULT_PATH)
  if(NOT SSVPLAN_OMPL_LIBRARY)
    find_library(SSVPLAN_OMPL_LIBRARY NAMES ompl REQUIRED)
  endif()
  target_include_directories(ssvplan_kinematics SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
  target_link_libraries(ssvplan_kinematics PRIVATE ${SSVPLAN_OMPL_LIBRARY})
  target_compile_definitions(ssvplan_kinematics PRIVATE SSVPLAN_WITH_OMPL=1)
endif()

if(SSVPLAN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SSVPLAN_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(SSVPLAN_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(SSVPLAN_BUILD_PYTHON)
  add_subdirectory(bindings)
endif()

if(SSVPLAN_INSTALL)
  install(DIRECTORY cpp/include/ssvplan DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(TARGETS ssvplan_core ssvplan_kinematics
          EXPORT ssvplanTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  set(SSVPLAN_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/ssvplan)
  # The robot library (description TOMLs and their URDFs, the files the Python package ships), so that
  # a controller loads a shipped robot with RobotModel::from_description_file(ssvplan_ROBOTS_DIR "/...").
  set(SSVPLAN_ROBOTS_DIR ${CMAKE_INSTALL_DATADIR}/ssvplan/robots)
  install(DIRECTORY python/ssvplan/data/robots/ DESTINATION ${SSVPLAN_ROBOTS_DIR}
          FILES_MATCHING PATTERN "*.toml" PATTERN "*.urdf")
  install(EXPORT ssvplanTargets NAMESPACE ssvplan:: DESTINATION ${SSVPLAN_CMAKE_DIR})
  configure_package_config_file(cmake/ssvplanConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/ssvplanConfig.cmake INSTALL_DESTINATION ${SSVPLAN_CMAKE_DIR}
    PATH_VARS SSVPLAN_ROBOTS_DIR)
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/ssvplanConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ssvplanConfig.cmake
                ${CMAKE_CURRENT_BINARY_DIR}/ssvplanConfigVersion.cmake
          DESTINATION ${SSVPLAN_CMAKE_DIR})
endif()
