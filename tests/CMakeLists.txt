# One Catch2 executable over every tests/test_*.cpp; ctest sees each TEST_CASE on its own.
file(GLOB UNVEIL_TEST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp")
add_executable(unveil_tests main.cpp support.cpp mcap_writer.cpp ${UNVEIL_TEST_SOURCES})
unveil_set_options(unveil_tests)
target_link_libraries(unveil_tests PRIVATE unveil::unveil Catch2::Catch2 nlohmann_json::nlohmann_json yaml-cpp
  PkgConfig::ZSTD PkgConfig::LZ4)  # the MCAP writer of test_io_mcap.cpp
target_compile_definitions(unveil_tests PRIVATE
  UNVEIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  UNVEIL_EXE="$<$<TARGET_EXISTS:unveil_cli>:$<TARGET_FILE:unveil_cli>>")
if(TARGET unveil_cli)
  add_dependencies(unveil_tests unveil_cli)
endif()
include(Catch)
catch_discover_tests(unveil_tests)

# An outside project that finds the installed package and links unveil::unveil.
add_test(NAME consumer_find_package
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBUILD_DIR=${PROJECT_BINARY_DIR}
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer-work -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/check.cmake)

# `unveil --version` prints the project's version (CMakeLists.txt, project(... VERSION ...)).
if(TARGET unveil_cli)
  string(REPLACE "." "\\." UNVEIL_VERSION_REGEX "${PROJECT_VERSION}")
  add_test(NAME cli_version COMMAND unveil_cli --version)
  set_tests_properties(cli_version PROPERTIES PASS_REGULAR_EXPRESSION "^unveil ${UNVEIL_VERSION_REGEX}\n$")
endif()
