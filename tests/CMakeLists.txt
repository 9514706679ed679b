# One Catch2 executable over every tests/test_*.cpp; ctest sees each TEST_CASE on its own.
file(GLOB UNVEIL_TEST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp")
add_executable(unveil_tests main.cpp support.cpp mcap_writer.cpp ${UNVEIL_TEST_SOURCES})
unveil_set_options(unveil_tests)
target_link_libraries(unveil_tests PRIVATE unveil::unveil Catch2::Catch2 nlohmann_json::nlohmann_json yaml-cpp
  PkgConfig::ZSTD PkgConfig::LZ4)  # the MCAP writer of test_io_mcap.cpp
target_link_libraries(unveil_tests PRIVATE opencv_core opencv_imgcodecs)  # test_cli_view.cpp reads the PNGs
target_compile_definitions(unveil_tests PRIVATE
  UNVEIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  UNVEIL_EXE="$<$<TARGET_EXISTS:unveil_cli>:$<TARGET_FILE:unveil_cli>>")
if(TARGET unveil_cli)
  add_dependencies(unveil_tests unveil_cli)
endif()
# test_io_rosbag1.cpp checks the ROS 1 reader against the ROS message headers' own deserialization
# and writes a bag with rosbag_storage's writer: the ROS headers for that file alone.
set(UNVEIL_TEST_ROS1_FLAGS)
foreach(dir ${UNVEIL_ROS1_INCLUDE_DIRS})
  list(APPEND UNVEIL_TEST_ROS1_FLAGS -isystem ${dir})
endforeach()
set_source_files_properties(test_io_rosbag1.cpp PROPERTIES COMPILE_OPTIONS "${UNVEIL_TEST_ROS1_FLAGS}")
target_link_libraries(unveil_tests PRIVATE ${UNVEIL_ROS1_LIBRARIES})
include(Catch)
catch_discover_tests(unveil_tests)

# The include graph between lib/'s modules runs one way (docs/design.md, "Modules"); the second test
# plants a back-include (control -> sim) and expects the check to name it.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME layers COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py
         --lib ${PROJECT_SOURCE_DIR}/lib)
add_test(NAME layers_fail_on_back_include COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py
         --lib ${PROJECT_SOURCE_DIR}/lib --plant ${PROJECT_SOURCE_DIR}/lib/src/control/roi.cpp:unveil/sim/vine_loop.hpp)
set_tests_properties(layers_fail_on_back_include PROPERTIES
  PASS_REGULAR_EXPRESSION "lib/src/control/roi.cpp:[0-9]+: includes \"unveil/sim/vine_loop.hpp\" \\(control may not reach sim\\)")

# An outside project that finds the installed package and links unveil::control alone, and
# unveil::unveil.
add_test(NAME consumer_find_package
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBUILD_DIR=${PROJECT_BINARY_DIR}
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer-work -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/check.cmake)

# `unveil --version` prints the project's version (CMakeLists.txt, project(... VERSION ...)).
if(TARGET unveil_cli)
  string(REPLACE "." "\\." UNVEIL_VERSION_REGEX "${PROJECT_VERSION}")
  add_test(NAME cli_version COMMAND unveil_cli --version)
  set_tests_properties(cli_version PROPERTIES PASS_REGULAR_EXPRESSION "^unveil ${UNVEIL_VERSION_REGEX}\n$")
endif()

# No function in lib/ and apps/ is longer than 100 lines (counted as clang-tidy's
# readability-function-size counts them); the second and third tests prove the check can fail, on
# a planted 101-line function beside one of exactly 100 lines.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  set(UNVEIL_FUNCTION_SIZE ${CMAKE_CURRENT_SOURCE_DIR}/check_function_size.py)
  set(UNVEIL_FUNCTION_SIZE_FIXTURE ${CMAKE_CURRENT_SOURCE_DIR}/fixtures/function_size/too_long.cpp)
  add_test(NAME function_size
    COMMAND Python3::Interpreter ${UNVEIL_FUNCTION_SIZE} --max-lines 100
            ${PROJECT_SOURCE_DIR}/lib ${PROJECT_SOURCE_DIR}/apps)
  add_test(NAME function_size_fails_on_fixture
    COMMAND Python3::Interpreter ${UNVEIL_FUNCTION_SIZE} --max-lines 100 ${UNVEIL_FUNCTION_SIZE_FIXTURE})
  set_tests_properties(function_size_fails_on_fixture PROPERTIES WILL_FAIL TRUE)
  add_test(NAME function_size_names_fixture
    COMMAND Python3::Interpreter ${UNVEIL_FUNCTION_SIZE} --max-lines 100 ${UNVEIL_FUNCTION_SIZE_FIXTURE})
  set_tests_properties(function_size_names_fixture PROPERTIES
    PASS_REGULAR_EXPRESSION "too_long\\.cpp:14: 101 lines: too_long\n$"
    FAIL_REGULAR_EXPRESSION "just_fits")
endif()

# The reading half of replay on large recordings (tests/bench/replay_read.sh): a program that
# measures, not a test.
add_executable(replay_read bench/replay_read.cpp mcap_writer.cpp)
unveil_set_options(replay_read)
target_link_libraries(replay_read PRIVATE unveil::unveil PkgConfig::ZSTD PkgConfig::LZ4)

# Where the views that unveil are, per random vine scene (docs/controller.md): measures, not a test.
add_executable(view_landscape bench/view_landscape.cpp)
unveil_set_options(view_landscape)
target_link_libraries(view_landscape PRIVATE unveil::unveil)

# The best view on the ROI boundary that the arm reaches, per random vine scene
# (docs/controller.md): measures, not a test.
add_executable(boundary_ceiling bench/boundary_ceiling.cpp)
unveil_set_options(boundary_ceiling)
target_link_libraries(boundary_ceiling PRIVATE unveil::unveil)
