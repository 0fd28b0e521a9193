find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per tests/cpp/test_*.cpp, so that an allocation-counting operator new in one test file
# cannot leak into another.
file(GLOB SSVPLAN_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/test_*.cpp)
foreach(source ${SSVPLAN_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ssvplan::kinematics GTest::gtest GTest::gtest_main ssvplan_warnings)
  # cpp/src and KDL/urdfdom: the kinematics tests check the private URDF -> KDL conversion against KDL.
  target_link_libraries(${name} PRIVATE ${orocos_kdl_LIBRARIES} urdfdom::urdfdom_model)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp ${PROJECT_SOURCE_DIR}/cpp/src
                             ${orocos_kdl_INCLUDE_DIRS})
  target_compile_definitions(${name} PRIVATE
    SSVPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SSVPLAN_DATA_DIR="${PROJECT_SOURCE_DIR}/python/ssvplan/data")
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120)
endforeach()
