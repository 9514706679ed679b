include(GNUInstallDirs)  # before CMAKE_INSTALL_INCLUDEDIR is used below (empty otherwise on a first configure)

# Two library targets. unveil_control (unveil::control) is the control law alone, Eigen only: the
# paper's equations (control/*.cpp except the fast v_c2 of prune*.cpp, which needs PCL's KD-tree and
# OpenMP) and the error type (core/). unveil (unveil::unveil) is everything else and links it.
# Sources are globbed so that each module adds its own .cpp without touching this file;
# CONFIGURE_DEPENDS re-globs on every build.
file(GLOB UNVEIL_CONTROL_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/core/*.cpp"
     "${CMAKE_CURRENT_SOURCE_DIR}/src/control/*.cpp")
list(FILTER UNVEIL_CONTROL_SOURCES EXCLUDE REGEX "/src/control/prune[a-z0-9_]*\\.cpp$")
file(GLOB_RECURSE UNVEIL_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
list(REMOVE_ITEM UNVEIL_SOURCES ${UNVEIL_CONTROL_SOURCES})
add_library(unveil_control SHARED ${UNVEIL_CONTROL_SOURCES})
add_library(unveil::control ALIAS unveil_control)
unveil_set_options(unveil_control)
set_target_properties(unveil_control PROPERTIES EXPORT_NAME control VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR})
target_include_directories(unveil_control PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(unveil_control PUBLIC Eigen3::Eigen)

# Shared, so that the private dependencies (OpenCV, yaml-cpp, FLANN, nlohmann-json) stay private:
# an outside project needs only Eigen and OpenMP to link unveil::unveil.
add_library(unveil SHARED ${UNVEIL_SOURCES})
add_library(unveil::unveil ALIAS unveil)
unveil_set_options(unveil)
set_target_properties(unveil PROPERTIES EXPORT_NAME unveil VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_include_directories(unveil PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Public: the control law, Eigen (control, robot) and PCL's point types (perception). Private: the rest.
target_link_libraries(unveil
  PUBLIC unveil_control Eigen3::Eigen unveil_pcl OpenMP::OpenMP_CXX
  PRIVATE opencv_core opencv_imgproc opencv_imgcodecs yaml-cpp nlohmann_json::nlohmann_json PkgConfig::FLANN
          PkgConfig::ZSTD PkgConfig::LZ4 ${UNVEIL_ROS1_LIBRARIES})
# ROS 1 bags: rosbag_storage's headers (and the ROS 2 pluginlib ones its bag.h pulls in) for this
# one file, as system headers.
set(UNVEIL_ROS1_FLAGS)
foreach(dir ${UNVEIL_ROS1_INCLUDE_DIRS})
  list(APPEND UNVEIL_ROS1_FLAGS -isystem ${dir})
endforeach()
set_source_files_properties(src/io/rosbag1.cpp PROPERTIES COMPILE_OPTIONS "${UNVEIL_ROS1_FLAGS}")

include(CMakePackageConfigHelpers)
install(TARGETS unveil_control unveil unveil_pcl EXPORT unveilTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT unveilTargets NAMESPACE unveil:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/unveil)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/unveilConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/unveilConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/unveil)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/unveilConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/unveilConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/unveilConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/unveil)

# The frustum kernels (prune*.cpp) vectorise sqrt and log: -fno-math-errno lets GCC use the vector
# sqrt, and glibc's vector math library (libmvec, x86_64) supplies the vector log. Without libmvec
# the same loops run with the scalar log.
set_source_files_properties(src/control/prune.cpp src/control/prune_brute.cpp src/control/prune_kdtree.cpp
  src/control/prune_frustum.cpp
  src/control/prune_frustum_avx2.cpp src/control/prune_frustum_avx512.cpp
  PROPERTIES COMPILE_OPTIONS "-fno-math-errno")
find_library(UNVEIL_LIBMVEC NAMES mvec)
if(UNVEIL_LIBMVEC AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_link_libraries(unveil PRIVATE ${UNVEIL_LIBMVEC})
  target_compile_definitions(unveil PRIVATE UNVEIL_HAVE_LIBMVEC)
endif()
