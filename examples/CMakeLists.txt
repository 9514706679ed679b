# The numbered examples: each a short program that prints what it computed and exits non-zero when
# the check it states fails. The test suite builds and runs them (ctest -R example_).
# 01 needs only the Eigen-only control law (unveil::control); the others the whole library.
add_executable(example_01_control_law 01_control_law.cpp)
target_link_libraries(example_01_control_law PRIVATE unveil::control)

add_executable(example_02_pipeline 02_pipeline.cpp)
target_link_libraries(example_02_pipeline PRIVATE unveil::unveil)
target_compile_definitions(example_02_pipeline PRIVATE UNVEIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(example_03_two_rate_loop 03_two_rate_loop.cpp)
target_link_libraries(example_03_two_rate_loop PRIVATE unveil::unveil)

foreach(example example_01_control_law example_02_pipeline example_03_two_rate_loop)
  unveil_set_options(${example})
  set_target_properties(${example} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/examples)
  if(UNVEIL_BUILD_TESTS)
    add_test(NAME ${example} COMMAND ${example})
  endif()
endforeach()
