# C++ examples built inside the project tree (the installed-package consumer is built separately).
file(GLOB SSVPLAN_EXAMPLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(source ${SSVPLAN_EXAMPLE_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(example_${name} ${source})
  target_link_libraries(example_${name} PRIVATE ssvplan::kinematics ssvplan_warnings)
  target_compile_definitions(example_${name} PRIVATE SSVPLAN_DATA_DIR="${PROJECT_SOURCE_DIR}/python/ssvplan/data")
endforeach()
