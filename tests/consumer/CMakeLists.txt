# An outside project: finds the installed unveil package (0.2 or a later 0.x). `consumer` links the
# Eigen-only control law unveil::control alone (no PCL, OpenCV or OpenMP on its command line);
# `consumer_full` links the whole library, unveil::unveil, with the same program.
cmake_minimum_required(VERSION 3.16)
project(unveil_consumer CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(unveil 0.2 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE unveil::control)
add_executable(consumer_full main.cpp)
target_link_libraries(consumer_full PRIVATE unveil::unveil)
# The version the package's version file reported, to compare with the installed unveil/version.hpp.
target_compile_definitions(consumer PRIVATE UNVEIL_PACKAGE_VERSION="${unveil_VERSION}")
target_compile_definitions(consumer_full PRIVATE UNVEIL_PACKAGE_VERSION="${unveil_VERSION}")
