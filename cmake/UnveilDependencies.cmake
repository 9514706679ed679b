# Every dependency comes from Debian's packages (see unveil.sh); nothing is downloaded at build time.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PCL 1.10 REQUIRED COMPONENTS common io kdtree filters search octree sample_consensus)
# PCL's own targets pull in all of VTK 9 (about 70 libraries on every link line), and on a second
# configure VTK's HDF5 lookup adds a bare `-lhdf5` that does not link on Debian 12. We use no VTK
# symbol, so this target carries only PCL's headers, definitions and the libraries we call.
add_library(unveil_pcl INTERFACE)
set(UNVEIL_PCL_INCLUDE_DIRS ${PCL_INCLUDE_DIRS})
list(REMOVE_ITEM UNVEIL_PCL_INCLUDE_DIRS /usr/include /usr/local/include)  # -isystem there breaks include_next
target_include_directories(unveil_pcl SYSTEM INTERFACE ${UNVEIL_PCL_INCLUDE_DIRS})
target_compile_definitions(unveil_pcl INTERFACE ${PCL_DEFINITIONS})
target_link_libraries(unveil_pcl INTERFACE ${PCL_FILTERS_LIBRARY} ${PCL_SAMPLE_CONSENSUS_LIBRARY} ${PCL_IO_LIBRARY}
  ${PCL_KDTREE_LIBRARY} ${PCL_SEARCH_LIBRARY} ${PCL_OCTREE_LIBRARY} ${PCL_COMMON_LIBRARY})
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FLANN REQUIRED IMPORTED_TARGET flann)
# MCAP chunk compression (io/mcap.cpp).
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
if(UNVEIL_BUILD_APPS)
  find_package(CLI11 REQUIRED)
endif()
if(UNVEIL_BUILD_TESTS)
  find_package(Catch2 2 REQUIRED)
endif()
# ROS 1 bags (io/rosbag1.cpp): UNVEIL_ROS1_INCLUDE_DIRS and UNVEIL_ROS1_LIBRARIES.
include(${CMAKE_CURRENT_LIST_DIR}/UnveilRos1.cmake)
