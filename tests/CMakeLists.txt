# One GoogleTest program per module, registered with ctest in tiers (labels; README: Tests):
#   unit      fast checks of one module (the quick tier: ctest -L unit, well under a minute)
#   e2e       whole runs of the simulator and the command line
#   realtime  runs at the robot's or camera's pace against the wall clock (EGM loopback, run)
#   slow      the long cross-checks (reference QP solvers, rendered vision, the shipped family)
include(GoogleTest)

# Registers `target`'s tests: those matching the gtest filters SLOW or REALTIME get that label, the rest
# `tier`. TIMEOUT (s) applies to all.
function(clearview_gtests target tier)
  cmake_parse_arguments(ARG "" "SLOW;REALTIME;TIMEOUT" "" ${ARGN})
  set(timeout 1500)
  if(ARG_TIMEOUT)
    set(timeout ${ARG_TIMEOUT})
  endif()
  set(others "")
  foreach(label slow realtime)
    string(TOUPPER ${label} key)
    if(ARG_${key})
      gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 TEST_FILTER "${ARG_${key}}"
                           PROPERTIES LABELS "${label}" TIMEOUT ${timeout})
      string(APPEND others ":${ARG_${key}}")
    endif()
  endforeach()
  if(others)
    string(SUBSTRING "${others}" 1 -1 others)
    set(filter "*-${others}")
  else()
    set(filter "*")
  endif()
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 TEST_FILTER "${filter}"
                       PROPERTIES LABELS "${tier}" TIMEOUT ${timeout})
endfunction()

add_executable(core_tests core/test_core.cpp)
target_link_libraries(core_tests PRIVATE clearview_core GTest::gtest_main)
clearview_gtests(core_tests unit)

add_executable(robots_tests
  robots/test_abb_axis_order.cpp
  robots/test_kinematics.cpp
  robots/test_robot_description.cpp
  robots/test_egm.cpp
  robots/test_simulated_dual_arm.cpp
)
target_link_libraries(robots_tests PRIVATE clearview_robots clearview_egm_proto GTest::gtest_main)
target_compile_definitions(robots_tests PRIVATE CLEARVIEW_TEST_DATA_DIR="${CLEARVIEW_DATA_DIR}")
clearview_gtests(robots_tests unit REALTIME "EgmDriver.*")

# The command-line tool itself: a user's check of a model file.
add_test(NAME app.model_prints_reference_pose
  COMMAND ${CMAKE_COMMAND} -DCLEARVIEW=$<TARGET_FILE:clearview> -P ${CMAKE_CURRENT_SOURCE_DIR}/app/model_command.cmake)

add_executable(servo_tests
  servo/test_servo_lag.cpp
  servo/test_servo_reference.cpp
  servo/test_collision.cpp
  servo/test_collision_pairs.cpp
  servo/test_controller_hold.cpp
  servo/test_features.cpp
  servo/test_fsm_guards.cpp
  servo/test_occlusion.cpp
  servo/test_qp_solvers.cpp
  servo/test_tasks_constraints.cpp
)
target_link_libraries(servo_tests PRIVATE clearview_servo clearview_robots visp_core visp_visual_features GTest::gtest_main)
target_compile_definitions(servo_tests PRIVATE CLEARVIEW_TEST_DATA_DIR="${CLEARVIEW_DATA_DIR}")
clearview_gtests(servo_tests unit
                 SLOW "QpSolvers.AgreeAndSatisfyKktOnRandomProblems:VpQuadProgSolver.*:ActiveSetSolver.DependentRowsAreHandledByTheDualStep")

# The controller's tick, with a global operator new hook (its own program: the hook replaces new everywhere).
add_executable(controller_allocation_tests servo/test_controller_allocations.cpp common/counting_new.cpp)
target_link_libraries(controller_allocation_tests PRIVATE clearview_servo GTest::gtest_main)
target_compile_definitions(controller_allocation_tests PRIVATE CLEARVIEW_TEST_DATA_DIR="${CLEARVIEW_DATA_DIR}")
clearview_gtests(controller_allocation_tests unit)

# The run's outputs and their thread (app/).
add_executable(app_tests app/test_fuzz_inputs.cpp app/test_image_draw.cpp app/test_run_metrics.cpp
                         app/test_run_output.cpp app/test_scene_picture.cpp app/test_settings_schema.cpp app/test_hand_eye_sim.cpp
                         app/test_sweep_cluster.cpp app/test_camera_pose_history.cpp)
target_link_libraries(app_tests PRIVATE clearview_app nlohmann_json::nlohmann_json visp_core visp_io Boost::program_options opencv_core
                                        opencv_imgcodecs GTest::gtest_main)
target_compile_definitions(app_tests PRIVATE CLEARVIEW_TEST_DATA_DIR="${CLEARVIEW_DATA_DIR}"
                           CLEARVIEW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
clearview_gtests(app_tests unit)

# RunRecorder's tick, with a global operator new hook (its own program, as the controller's).
add_executable(recorder_allocation_tests app/test_recorder_allocations.cpp common/counting_new.cpp)
target_link_libraries(recorder_allocation_tests PRIVATE clearview_app GTest::gtest_main)
target_compile_definitions(recorder_allocation_tests PRIVATE CLEARVIEW_TEST_DATA_DIR="${CLEARVIEW_DATA_DIR}")
clearview_gtests(recorder_allocation_tests unit)

# End-to-end scenario runs (the paper's experiments and robustness variants).
add_executable(scenario_tests scenarios/test_scenarios.cpp)
target_link_libraries(scenario_tests PRIVATE clearview_app nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(scenario_tests PRIVATE CLEARVIEW_TEST_DATA_DIR="${CLEARVIEW_DATA_DIR}")
clearview_gtests(scenario_tests e2e SLOW "RenderedVision.*:Family.*" TIMEOUT 300)

# The command line: exit codes and messages of `clearview sim`.
add_test(NAME app.sim_command_line
  COMMAND ${CMAKE_COMMAND} -DCLEARVIEW=$<TARGET_FILE:clearview> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/sim-cli
          -P ${CMAKE_CURRENT_SOURCE_DIR}/app/sim_command.cmake)

# A run reproduced exactly, and the comparer of two builds (tests/app/compare_runs.sh) telling runs apart.
add_test(NAME app.runs_reproduce_exactly
  COMMAND ${CMAKE_COMMAND} -DCLEARVIEW=$<TARGET_FILE:clearview> -DDATA=${CLEARVIEW_DATA_DIR}
          -DSCRIPT=${CMAKE_CURRENT_SOURCE_DIR}/app/compare_runs.sh -DOUT=${CMAKE_CURRENT_BINARY_DIR}/runs-reproduce
          -P ${CMAKE_CURRENT_SOURCE_DIR}/app/runs_reproduce.cmake)

# `clearview sweep`: argument errors, a small family, a dry run, Ctrl-C.
add_test(NAME app.sweep_command_line
  COMMAND ${CMAKE_COMMAND} -DCLEARVIEW=$<TARGET_FILE:clearview> -DDATA=${CLEARVIEW_DATA_DIR}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/sweep-cli -P ${CMAKE_CURRENT_SOURCE_DIR}/app/sweep_command.cmake)

# Sweeps in shards and their merge (issue 34): identical to the single run's report; every refusal.
add_test(NAME app.sweep_shards
  COMMAND ${CMAKE_COMMAND} -DCLEARVIEW=$<TARGET_FILE:clearview> -DDATA=${CLEARVIEW_DATA_DIR}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/sweep-shards -P ${CMAKE_CURRENT_SOURCE_DIR}/app/sweep_shards.cmake)
set_tests_properties(app.sweep_shards PROPERTIES LABELS "e2e" TIMEOUT 300)

# A real single-node Slurm started by the test: --slurm 4 --submit, the merge job's report checked. Exit 77
# (skipped, not passed) only where the daemons cannot start.
add_test(NAME app.slurm_sweep
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/app/slurm_sweep.sh $<TARGET_FILE:clearview> ${CLEARVIEW_DATA_DIR}
          ${CMAKE_CURRENT_BINARY_DIR}/slurm-sweep)
set_tests_properties(app.slurm_sweep PROPERTIES LABELS "slurm" SKIP_RETURN_CODE 77 TIMEOUT 300)

# The run's MCAP file read back by @mcap/core and checked against @foxglove/schemas (issue 32), with the
# shipped Foxglove layout; a file with a flipped byte refused.
add_test(NAME app.mcap_view
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/app/mcap_view.sh $<TARGET_FILE:clearview>
          ${CMAKE_CURRENT_SOURCE_DIR}/app/mcap ${CLEARVIEW_DATA_DIR}/viewers/foxglove-layout.json
          ${CMAKE_CURRENT_BINARY_DIR}/mcap-view)
set_tests_properties(app.mcap_view PROPERTIES LABELS "e2e" TIMEOUT 300)

add_executable(tracking_tests tracking/test_apriltag.cpp tracking/test_cao_model.cpp tracking/test_model_tracker.cpp
                              tracking/test_scene.cpp tracking/test_scene_renderer.cpp tracking/test_object_tracker.cpp
                              tracking/test_vision_thread.cpp tracking/test_pose_refinement.cpp
                              tracking/test_camera_calibration.cpp tracking/test_hand_eye.cpp)
target_link_libraries(tracking_tests PRIVATE clearview_tracking visp_core visp_io visp_vision visp_robot
                                             opencv_core opencv_imgproc opencv_calib3d GTest::gtest_main)
# Real recorded test data shipped by Debian (visp-images-data, installed by setup.sh).
set(CLEARVIEW_VISP_IMAGES "/usr/share/visp-images-data/ViSP-images" CACHE PATH "visp-images-data folder")
target_compile_definitions(tracking_tests PRIVATE CLEARVIEW_TEST_DATA_DIR="${CLEARVIEW_DATA_DIR}"
                           CLEARVIEW_VISP_IMAGES="${CLEARVIEW_VISP_IMAGES}")
clearview_gtests(tracking_tests unit SLOW "ObjectTracker.TheRegionSearchFindsWhatTheWholeImageSearchFinds"
                 REALTIME "VisionThread.*")

add_executable(teleop_tests teleop/test_masters.cpp teleop/test_falcon.cpp)
target_link_libraries(teleop_tests PRIVATE clearview_teleop PkgConfig::SDL2 GTest::gtest_main)
clearview_gtests(teleop_tests unit)

add_test(NAME app.track_command_line
  COMMAND ${CMAKE_COMMAND} -DCLEARVIEW=$<TARGET_FILE:clearview> -DDATA=${CLEARVIEW_DATA_DIR}
          -DIMAGES=${CLEARVIEW_VISP_IMAGES} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/track-cli
          -P ${CMAKE_CURRENT_SOURCE_DIR}/app/track_command.cmake)

add_test(NAME app.calibrate_hand_eye_egm
  COMMAND ${CMAKE_COMMAND} -DCLEARVIEW=$<TARGET_FILE:clearview> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/calibrate-egm
          -P ${CMAKE_CURRENT_SOURCE_DIR}/app/calibrate_egm.cmake)
set_tests_properties(app.calibrate_hand_eye_egm PROPERTIES LABELS "e2e;realtime" TIMEOUT 120)

add_test(NAME app.calibrate_command_line
  COMMAND ${CMAKE_COMMAND} -DCLEARVIEW=$<TARGET_FILE:clearview> -DIMAGES=${CLEARVIEW_VISP_IMAGES}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/calibrate-cli -P ${CMAKE_CURRENT_SOURCE_DIR}/app/calibrate_command.cmake)
set_tests_properties(app.calibrate_command_line PROPERTIES LABELS "e2e")

# Bad input refused with exit 2 and outputs that cannot be written failing with exit 1, across the commands.
add_test(NAME app.bad_input_refused
  COMMAND ${CMAKE_COMMAND} -DCLEARVIEW=$<TARGET_FILE:clearview> -DDATA=${CLEARVIEW_DATA_DIR}
          -DIMAGES=${CLEARVIEW_VISP_IMAGES} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/bad-input
          -P ${CMAKE_CURRENT_SOURCE_DIR}/app/bad_input.cmake)

# `clearview run` on the simulated robot and, over EGM, on `clearview fake-egm` (127.0.0.1).
add_test(NAME app.run_command_line
  COMMAND ${CMAKE_COMMAND} -DCLEARVIEW=$<TARGET_FILE:clearview> -DDATA=${CLEARVIEW_DATA_DIR}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/run-cli
          -P ${CMAKE_CURRENT_SOURCE_DIR}/app/run_command.cmake)

# Issue 13's attacks from the robot's address, end to end: `clearview run --robot egm` against
# `clearview fake-egm --attack ...`, each row with its expected outcome.
add_test(NAME app.egm_attacks
  COMMAND ${CMAKE_COMMAND} -DCLEARVIEW=$<TARGET_FILE:clearview> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/egm-attacks
          -P ${CMAKE_CURRENT_SOURCE_DIR}/app/egm_attacks.cmake)

# Installed into a temporary prefix and moved: clearview finds its data relative to itself.
add_test(NAME app.install_relocatable
  COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR} -DSOURCE=${PROJECT_SOURCE_DIR}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/install -P ${CMAKE_CURRENT_SOURCE_DIR}/app/install.cmake)

# The arrows between modules (docs/architecture.md), and a check that the check can fail.
add_test(NAME architecture.include_arrows
  COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/architecture.cmake)
add_test(NAME architecture.include_check_fails_on_a_crossing
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/architecture
          -P ${CMAKE_CURRENT_SOURCE_DIR}/architecture_selftest.cmake)
set_tests_properties(architecture.include_arrows architecture.include_check_fails_on_a_crossing
                     PROPERTIES LABELS "unit")

# The command-line tests' tiers.
set_tests_properties(app.model_prints_reference_pose app.sim_command_line app.sweep_command_line app.runs_reproduce_exactly
                     app.track_command_line app.bad_input_refused app.install_relocatable PROPERTIES LABELS "e2e")
set_tests_properties(app.run_command_line app.egm_attacks PROPERTIES LABELS "e2e;realtime")
# Its lagged EGM run checks the state sequence a real-time run goes through: alone, no other test's two
# threads delay its ticks (it lasts about 30 s).
set_tests_properties(app.run_command_line PROPERTIES RUN_SERIAL TRUE)
