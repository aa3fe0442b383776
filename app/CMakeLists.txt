# The `clearview` executable: subcommands wiring the modules together. The commands live in a library so
# that the end-to-end tests can run scenarios in-process.
add_library(clearview_app STATIC
  bench_command.cpp
  bench_tick.cpp
  camera_view.cpp
  image_draw.cpp
  command_settings.cpp
  interrupt.cpp
  velocity_plot.cpp
  model_command.cpp
  run_plots.cpp
  scenario.cpp
  output_files.cpp
  sim_command.cpp
  sweep.cpp
  sweep_cluster.cpp
  sweep_command.cpp
  recording.cpp
  run_command.cpp
  run_log.cpp
  run_metrics.cpp
  run_output.cpp
  run_recorder.cpp
  run_vision.cpp
  sim_runner.cpp
  track_command.cpp
)
clearview_include_root(clearview_app app ${CMAKE_CURRENT_SOURCE_DIR})
# The version a sweep's fingerprint names (sweep_cluster.cpp only: a version change rebuilds one file).
set_source_files_properties(sweep_cluster.cpp PROPERTIES COMPILE_DEFINITIONS CLEARVIEW_VERSION="${PROJECT_VERSION}")
target_link_libraries(clearview_app
    PUBLIC clearview_core clearview_robots clearview_servo clearview_teleop clearview_tracking
    PRIVATE visp_core visp_gui visp_io nlohmann_json::nlohmann_json Boost::program_options)

add_executable(clearview main.cpp)
target_link_libraries(clearview PRIVATE clearview_app)
# build/clearview, as README's commands expect.
set_target_properties(clearview PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
install(TARGETS clearview RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
