# A controller project that uses the *installed* ssvplan: proves that find_package(ssvplan) works.
cmake_minimum_required(VERSION 3.20)
project(ssvplan_consumer LANGUAGES CXX)
find_package(ssvplan 0.1 CONFIG REQUIRED)
add_executable(ssvplan_consumer main.cpp)
target_link_libraries(ssvplan_consumer PRIVATE ssvplan::core ssvplan::kinematics)
target_compile_features(ssvplan_consumer PRIVATE cxx_std_17)
