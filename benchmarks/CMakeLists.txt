find_package(benchmark REQUIRED)
find_package(fcl REQUIRED)  # peer for the distance benchmark

file(GLOB SSVPLAN_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(source ${SSVPLAN_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ssvplan::kinematics benchmark::benchmark ssvplan_warnings)
  target_compile_definitions(${name} PRIVATE SSVPLAN_DATA_DIR="${PROJECT_SOURCE_DIR}/python/ssvplan/data")
endforeach()
if(TARGET bench_distance)
  target_link_libraries(bench_distance PRIVATE fcl)
endif()
