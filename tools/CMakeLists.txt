# The wheelsight command line: one file per subcommand (cmd_*.cc), each
# registering itself; no algorithm lives here.
file(GLOB WS_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(wheelsight ${WS_TOOL_SOURCES})
target_link_libraries(wheelsight PRIVATE wheelsight_sensors wheelsight_detect wheelsight_live wheelsight_eval wheelsight_jobs CLI11::CLI11)
