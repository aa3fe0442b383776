# The `clearview` executable: subcommands wiring the modules together.
add_executable(clearview
  main.cpp
  model_command.cpp
  run_plots.cpp
  scenario.cpp
  settings.cpp
  sim_command.cpp
  sim_runner.cpp
)
target_include_directories(clearview PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(clearview PRIVATE clearview_robots clearview_servo clearview_teleop visp_core
                      nlohmann_json::nlohmann_json Boost::program_options)
# build/clearview, as README's commands expect.
set_target_properties(clearview PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
