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
# ROS 1 bags (io/rosbag1.cpp): Debian's rosbag_storage (librosbag-storage-dev) and its message
# serialization. Its bag.h includes pluginlib, which Debian ships from ROS 2 with its own include
# directories; rosbag_storage's pkg-config file names a pluginlib.pc that Debian does not ship, and
# its catkin config runs ament's Python, so both are found here by hand. Only io/rosbag1.cpp sees
# these headers (lib/CMakeLists.txt), and the libraries are linked privately.
set(UNVEIL_ROS1_INCLUDE_DIRS)
foreach(header pluginlib/class_loader.hpp class_loader/multi_library_class_loader.hpp rcpputils/shared_library.hpp
               rcutils/shared_library.h ament_index_cpp/get_package_prefix.hpp)
  string(REGEX REPLACE "/.*" "" pkg "${header}")
  string(MAKE_C_IDENTIFIER "UNVEIL_ROS1_${pkg}_DIR" var)
  find_path(${var} ${header} PATH_SUFFIXES ${pkg} REQUIRED)
  list(APPEND UNVEIL_ROS1_INCLUDE_DIRS ${${var}})
endforeach()
find_path(UNVEIL_ROSBAG_INCLUDE_DIR rosbag/bag.h REQUIRED)
set(UNVEIL_ROS1_LIBRARIES)
foreach(lib rosbag_storage roscpp_serialization rostime bz2)
  string(MAKE_C_IDENTIFIER "UNVEIL_LIB_${lib}" var)
  find_library(${var} ${lib} REQUIRED)
  list(APPEND UNVEIL_ROS1_LIBRARIES ${${var}})
endforeach()
