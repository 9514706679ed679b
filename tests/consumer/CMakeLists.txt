# An outside project: finds the installed unveil package and links unveil::unveil.
cmake_minimum_required(VERSION 3.16)
project(unveil_consumer CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(unveil REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE unveil::unveil)
