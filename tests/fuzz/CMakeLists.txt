# libFuzzer targets for every parser the tools expose. A separate small project, built with clang
# only (the normal build never needs clang):
#   cmake -S tests/fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang
# tests/fuzz/run.sh does that and runs each target. The parser sources are compiled here with
# coverage instrumentation and ASan + UBSan; PCL and yaml-cpp come as Debian builds them (their
# memcpy/malloc calls still go through ASan's interceptors).
cmake_minimum_required(VERSION 3.16)
project(unveil_fuzz C CXX)  # C: PCL's config pulls VTK, whose config needs MPI::MPI_C

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "The fuzz targets need clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++ "
                      "(Debian: apt-get install clang libclang-rt-dev)")
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
# -O1 -g and asserts on: the usual libFuzzer setting (fast enough, readable stack traces).
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O1 -g")

get_filename_component(UNVEIL_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PCL 1.10 REQUIRED COMPONENTS common io)
find_package(yaml-cpp REQUIRED)

set(UNVEIL_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)

# Exactly the library sources the parsers run (not the whole library: no OpenCV/FLANN here).
add_library(unveil_parsers STATIC
  ${UNVEIL_ROOT}/lib/src/io/pcd.cpp
  ${UNVEIL_ROOT}/lib/src/io/config.cpp
  ${UNVEIL_ROOT}/lib/src/io/cli_parse.cpp
  ${UNVEIL_ROOT}/lib/src/core/error.cpp
  ${UNVEIL_ROOT}/lib/src/control/params.cpp
  ${UNVEIL_ROOT}/lib/src/render/vine_scene.cpp
  ${UNVEIL_ROOT}/lib/src/render/realsense.cpp)  # vine_scene.cpp calls its look_at and renderer
target_include_directories(unveil_parsers PUBLIC ${UNVEIL_ROOT}/lib/include)
set(UNVEIL_FUZZ_PCL_INCLUDE_DIRS ${PCL_INCLUDE_DIRS})
list(REMOVE_ITEM UNVEIL_FUZZ_PCL_INCLUDE_DIRS /usr/include /usr/local/include)
target_include_directories(unveil_parsers SYSTEM PUBLIC ${UNVEIL_FUZZ_PCL_INCLUDE_DIRS})
target_compile_definitions(unveil_parsers PUBLIC ${PCL_DEFINITIONS})
target_compile_options(unveil_parsers PRIVATE ${UNVEIL_FUZZ_SANITIZERS} -fsanitize=fuzzer-no-link)
# Only PCL's io and common libraries (PCL's own targets would pull all of VTK onto the link line).
target_link_libraries(unveil_parsers PUBLIC Eigen3::Eigen ${PCL_IO_LIBRARY} ${PCL_COMMON_LIBRARY} yaml-cpp)

# The ROS 2 recording readers (MCAP, CDR, PointCloud2) and their decompressors.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
add_library(unveil_ros_readers STATIC ${UNVEIL_ROOT}/lib/src/io/mcap.cpp ${UNVEIL_ROOT}/lib/src/io/ros_msgs.cpp
                                      ${UNVEIL_ROOT}/lib/src/io/read_buffer.cpp)
target_compile_options(unveil_ros_readers PRIVATE ${UNVEIL_FUZZ_SANITIZERS} -fsanitize=fuzzer-no-link)
target_link_libraries(unveil_ros_readers PUBLIC unveil_parsers PkgConfig::ZSTD PkgConfig::LZ4)

# ROS 1 bags: the scan and Debian's rosbag_storage (not instrumented: its crashes still show).
include(${UNVEIL_ROOT}/cmake/UnveilRos1.cmake)
add_library(unveil_rosbag1_reader STATIC ${UNVEIL_ROOT}/lib/src/io/rosbag1.cpp)
target_include_directories(unveil_rosbag1_reader SYSTEM PRIVATE ${UNVEIL_ROS1_INCLUDE_DIRS})
target_compile_options(unveil_rosbag1_reader PRIVATE ${UNVEIL_FUZZ_SANITIZERS} -fsanitize=fuzzer-no-link)
target_link_libraries(unveil_rosbag1_reader PUBLIC unveil_ros_readers ${UNVEIL_ROS1_LIBRARIES})

foreach(target fuzz_pcd fuzz_control_yaml fuzz_scene_yaml fuzz_cli_numbers fuzz_mcap fuzz_rosbag1)
  add_executable(${target} ${target}.cpp)
  target_compile_options(${target} PRIVATE ${UNVEIL_FUZZ_SANITIZERS} -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE ${UNVEIL_FUZZ_SANITIZERS} -fsanitize=fuzzer)
  target_link_libraries(${target} PRIVATE unveil_parsers unveil_ros_readers unveil_rosbag1_reader)
endforeach()
