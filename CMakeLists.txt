# unveil: reaching and unveiling a partly occluded object of interest (Papageorgiou et al.).
cmake_minimum_required(VERSION 3.16)
# C is declared on purpose: PCL 1.13's config pulls VTK 9.1, whose config needs MPI::MPI_C.
project(unveil VERSION 0.2.0 LANGUAGES C CXX)

option(UNVEIL_BUILD_APPS "Build the unveil command-line tool" ON)
option(UNVEIL_BUILD_TESTS "Build the Catch2 test suite" ON)
option(UNVEIL_BUILD_EXAMPLES "Build the numbered examples in examples/ (run by the test suite)" ON)
option(UNVEIL_SANITIZE "Build everything with AddressSanitizer and UBSan" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)
include(UnveilWarnings)
include(UnveilDependencies)

add_subdirectory(lib)

# unveil/version.hpp, from the project's version above: the library installs it, the tool prints it
# (`unveil --version`).
# In the build tree only the tool includes it; installed, it sits beside the other headers.
configure_file(cmake/version.hpp.in ${PROJECT_BINARY_DIR}/include/unveil/version.hpp @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/include/unveil/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/unveil)
# The API reference's Doxygen configuration, with the version above: `./unveil.sh docs` runs it.
configure_file(cmake/Doxyfile.in ${PROJECT_BINARY_DIR}/Doxyfile @ONLY)
if(UNVEIL_BUILD_APPS)
  add_subdirectory(apps)
  target_include_directories(unveil_cli PRIVATE ${PROJECT_BINARY_DIR}/include)
endif()
if(UNVEIL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(UNVEIL_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
