# ROS 1 bags (lib/src/io/rosbag1.cpp): Debian's rosbag_storage (librosbag-storage-dev), its message
# serialization and libbz2. Its bag.h includes pluginlib, which Debian ships from ROS 2 with its own
# include directories; rosbag_storage's pkg-config file names a pluginlib.pc that Debian does not
# ship, and its catkin config runs ament's Python, so both are found here by hand. Only
# io/rosbag1.cpp sees these headers (lib/CMakeLists.txt), and the libraries are linked privately.
# Sets UNVEIL_ROS1_INCLUDE_DIRS and UNVEIL_ROS1_LIBRARIES; the fuzz project includes it too.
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
foreach(lib rosbag_storage roscpp_serialization rostime cpp_common console_bridge bz2)
  string(MAKE_C_IDENTIFIER "UNVEIL_LIB_${lib}" var)
  find_library(${var} ${lib} REQUIRED)
  list(APPEND UNVEIL_ROS1_LIBRARIES ${${var}})
endforeach()
