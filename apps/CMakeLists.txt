# One executable, `unveil`; each subcommand is one file in apps/unveil/ that registers itself.
file(GLOB UNVEIL_APP_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/unveil/*.cpp")
add_executable(unveil_cli ${UNVEIL_APP_SOURCES})
set_target_properties(unveil_cli PROPERTIES OUTPUT_NAME unveil RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
unveil_set_options(unveil_cli)
# The figure scripts, by absolute path: __FILE__ is relative when a compiler cache rewrites paths.
target_compile_definitions(unveil_cli PRIVATE UNVEIL_PLOTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/plots")
target_link_libraries(unveil_cli PRIVATE unveil::unveil CLI11::CLI11 nlohmann_json::nlohmann_json yaml-cpp)
include(GNUInstallDirs)
install(TARGETS unveil_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
