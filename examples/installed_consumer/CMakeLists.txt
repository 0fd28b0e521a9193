# A controller project that uses the *installed* ssvplan: proves that find_package(ssvplan) works.
cmake_minimum_required(VERSION 3.20)
project(ssvplan_consumer LANGUAGES CXX)
find_package(ssvplan 0.1 CONFIG REQUIRED)
add_executable(ssvplan_consumer main.cpp)
target_link_libraries(ssvplan_consumer PRIVATE ssvplan::core ssvplan::kinematics)
target_compile_features(ssvplan_consumer PRIVATE cxx_std_17)
# The package's robot library: the consumer loads the shipped KR6 R700 sixx from it.
target_compile_definitions(ssvplan_consumer PRIVATE SSVPLAN_ROBOTS_DIR="${ssvplan_ROBOTS_DIR}")
