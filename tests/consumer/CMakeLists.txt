# An outside project: finds the installed unveil package (0.2 or a later 0.x) and links unveil::unveil.
cmake_minimum_required(VERSION 3.16)
project(unveil_consumer CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(unveil 0.2 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE unveil::unveil)
# The version the package's version file reported, to compare with the installed unveil/version.hpp.
target_compile_definitions(consumer PRIVATE UNVEIL_PACKAGE_VERSION="${unveil_VERSION}")
