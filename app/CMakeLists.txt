# The `clearview` executable: subcommands wiring the modules together. The commands live in a library so
# that the end-to-end tests can run scenarios in-process.

# The run's MCAP file (run_mcap.cpp): Foxglove's message schemas and clearview's own, in protobuf, and
# zstd for the chunks.
find_package(Protobuf REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs imgproc)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
protobuf_generate_cpp(MCAP_PROTO_SRCS MCAP_PROTO_HDRS proto/foxglove.proto proto/clearview.proto)
add_library(clearview_mcap_proto STATIC ${MCAP_PROTO_SRCS})
target_include_directories(clearview_mcap_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(clearview_mcap_proto PUBLIC protobuf::libprotobuf)
target_compile_options(clearview_mcap_proto PRIVATE -w)  # generated code: not ours to hold to -Wextra

add_library(clearview_app STATIC
  bench_command.cpp
  bench_tick.cpp
  bench_track.cpp
  calibrate_command.cpp
  camera_pose_history.cpp
  camera_view.cpp
  controller_stats.cpp
  image_draw.cpp
  image_input.cpp
  command_settings.cpp
  hand_eye_procedure.cpp
  interrupt.cpp
  mcap_writer.cpp
  velocity_plot.cpp
  model_command.cpp
  run_plots.cpp
  camera_calibration.cpp
  scenario.cpp
  sim_box.cpp
  scene_picture.cpp
  output_files.cpp
  sim_command.cpp
  sweep.cpp
  sweep_cluster.cpp
  sweep_command.cpp
  recording.cpp
  run_command.cpp
  run_log.cpp
  run_mcap.cpp
  run_metrics.cpp
  run_motion.cpp
  run_output.cpp
  run_recorder.cpp
  run_summary.cpp
  run_vision.cpp
  vision_source.cpp
  sim_runner.cpp
  track_command.cpp
)
clearview_include_root(clearview_app app ${CMAKE_CURRENT_SOURCE_DIR})
# The version a sweep's fingerprint names (sweep_cluster.cpp only: a version change rebuilds one file).
set_source_files_properties(sweep_cluster.cpp PROPERTIES COMPILE_DEFINITIONS CLEARVIEW_VERSION="${PROJECT_VERSION}")
target_link_libraries(clearview_app
    PUBLIC clearview_core clearview_robots clearview_servo clearview_teleop clearview_tracking
    PRIVATE visp_core visp_detection visp_gui visp_io nlohmann_json::nlohmann_json Boost::program_options PkgConfig::APRILTAG
            clearview_mcap_proto PkgConfig::ZSTD opencv_core opencv_imgcodecs opencv_imgproc)

add_executable(clearview main.cpp)
target_link_libraries(clearview PRIVATE clearview_app)
# build/clearview, as README's commands expect.
set_target_properties(clearview PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
install(TARGETS clearview RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
