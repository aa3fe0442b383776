# `clearview run`: against a stand-in robot controller speaking EGM on 127.0.0.1 (clearview fake-egm, run
# alongside in the same pipeline), on the simulated robot, and its input errors. Ctrl-C (SIGINT) brings the
# robot to rest and still writes the run directory.
file(REMOVE_RECURSE ${OUT})
file(MAKE_DIRECTORY ${OUT})
# A pipeline runs both at once; fake-egm comes last (CMake reads the last one's output) and stops 1 s after
# clearview run stops answering. The watchdog is 100 ms, not 50: a loaded test machine must not trip it.
execute_process(COMMAND ${CLEARVIEW} run --robot egm --egm-host 127.0.0.1 --egm.port_left 28511 --egm.port_right 28512 --egm.watchdog_ms 100
                        --headless --quiet
                        --set duration=12 --out ${OUT}/egm
                COMMAND ${CLEARVIEW} fake-egm --duration 30 --until-idle 1 --egm.port_left 28511 --egm.port_right 28512
                RESULTS_VARIABLE rcs OUTPUT_VARIABLE out ERROR_VARIABLE err)
file(READ ${OUT}/egm/summary.json summary)
# The whole run on the link (3000 ticks, no fault), the teleoperation started (S_A visited), and no ground
# truth: the scenario's boxes describe no real cell, so summary.json has no hidden, touched or goal-reached
# figures and no verdict.
if(NOT rcs STREQUAL "0;0" OR NOT summary MATCHES "\"ticks\": 3000," OR NOT summary MATCHES "\"A\""
   OR NOT summary MATCHES "\"robot\": \"external\"" OR NOT summary MATCHES "\"robot_fault\": null"
   OR summary MATCHES "\"(occluded_ticks|collision_ticks|goal_reached|min_occlusion_margin_px)\""
   OR NOT summary MATCHES "\"success\": null"
   OR NOT EXISTS ${OUT}/egm/scene.png)
  message(FATAL_ERROR "run --robot egm against fake-egm (and its scene.png, the boxes as measured): exits "
                      "${rcs}\n${summary}\n${out}\n${err}")
endif()
# fake-egm checked every reference it got: finite, within the limits, no jump.
if(NOT out MATCHES "fake EGM left: [0-9]+ states sent, [0-9]+ references, 0 non-finite, 0 beyond limits, 0 jumps")
  message(FATAL_ERROR "fake-egm's checks:\n${out}\n${err}")
endif()

# The same against a stand-in that answers as a real cell does, 12 ms of delay each way and a 30 ms servo lag
# (docs/calibration.md): the defaults (the controller solving from its own reference) run the scene's S A O A C
# as the simulator does and the robot never leaves the reference (no re-seed, no jump). (On the paper's lower
# box, reach-behind-low-box.ini, solved from the feedback, this run went S A O A, a needless S_O, and was
# still short of S_C at 12 s.) Held against a loaded machine, CI's being shared: S_C comes at about 9.4 s
# here and the run lasts 16 s; and QP fallbacks, none on an idle machine, are allowed on under 2 % of the
# ticks. They come when the wall clock's ticks are late: 20 on a CI run, and beside busy loops on this
# machine's 2 cores 2 in one run of six (four loops, all in S_C, the tool arm's wrist box crossing the goal's
# line of sight on the last centimetres) and 1 in one of three (eight loops, before S_C). Every fallback
# relaxed the protected rows and kept the collision rows.
execute_process(COMMAND ${CLEARVIEW} run --robot egm --egm-host 127.0.0.1 --egm.port_left 28521 --egm.port_right 28522 --egm.watchdog_ms 100
                        --headless --quiet --set duration=16 --out ${OUT}/egm-lagged
                COMMAND ${CLEARVIEW} fake-egm --duration 40 --until-idle 1 --egm.port_left 28521 --egm.port_right 28522
                        --lag_ms 30 --delay_ms 12
                RESULTS_VARIABLE rcs OUTPUT_VARIABLE out ERROR_VARIABLE err)
file(READ ${OUT}/egm-lagged/summary.json summary)
string(JSON states GET "${summary}" states)
string(JSON failures GET "${summary}" qp_failures)
string(JSON ticks GET "${summary}" ticks)
string(JSON reseeds GET "${summary}" motion reference_reseeds)
math(EXPR allowed "${ticks} / 50")
if(NOT rcs STREQUAL "0;0" OR NOT states STREQUAL "[ \"S\", \"A\", \"O\", \"A\", \"C\" ]" OR NOT failures LESS allowed
   OR NOT reseeds EQUAL 0
   OR NOT out MATCHES "fake EGM left: [0-9]+ states sent, [0-9]+ references, 0 non-finite, 0 beyond limits, 0 jumps")
  message(FATAL_ERROR "run --robot egm against a lagged fake-egm: exits ${rcs}, states ${states}, "
                      "${failures} QP failures (under ${allowed} allowed), ${reseeds} re-seeds\n${out}\n${err}")
endif()

execute_process(COMMAND ${CLEARVIEW} run --robot sim --headless --quiet --set duration=1 --out ${OUT}/sim
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT EXISTS ${OUT}/sim/summary.json)
  message(FATAL_ERROR "run --robot sim: exit ${rc}\n${out}\n${err}")
endif()

file(WRITE ${OUT}/bad.ini "robot = egm\negm.port_left = 70000\n")
execute_process(COMMAND ${CLEARVIEW} run --config ${OUT}/bad.ini --headless RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 2 OR NOT err MATCHES "bad.ini: egm.port_left = '70000': must lie in \\[1, 65535\\]")
  message(FATAL_ERROR "bad config value: exit ${rc}: ${err}")
endif()
execute_process(COMMAND ${CLEARVIEW} run --robot ur5 --headless RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 2 OR NOT err MATCHES "command line: robot = 'ur5': expected one of sim \\| egm")
  message(FATAL_ERROR "bad --robot: exit ${rc}: ${err}")
endif()
execute_process(COMMAND ${CLEARVIEW} run --robot egm --egm.port_left 28611 --egm.port_right 28612 --egm.connect_s 0.3
                        --headless RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 1 OR NOT err MATCHES "no EGM session")
  message(FATAL_ERROR "no robot: exit ${rc}: ${err}")
endif()

# Ctrl-C after 2 s of a 10 s run on the fake robot: stopped, at rest, outputs written.
execute_process(COMMAND timeout --preserve-status -s INT 2.5 ${CLEARVIEW} run --robot egm --egm.port_left 28711 --egm.port_right 28712 --egm.watchdog_ms 100
                        --headless --quiet --set duration=10 --out ${OUT}/interrupted
                COMMAND ${CLEARVIEW} fake-egm --duration 30 --until-idle 1 --egm.port_left 28711 --egm.port_right 28712
                RESULTS_VARIABLE rcs OUTPUT_VARIABLE out ERROR_VARIABLE err)
file(READ ${OUT}/interrupted/summary.json summary)
# Interrupted is exit 1 (README's exit-code rule; it was 0).
if(NOT summary MATCHES "\"interrupted\": true" OR NOT EXISTS ${OUT}/interrupted/log.csv OR NOT rcs MATCHES "^1;")
  message(FATAL_ERROR "Ctrl-C: exits ${rcs}\n${summary}\n${err}")
endif()
# On the simulated robot too, and the robot is ramped to rest before the outputs close, as a real one is
# (the camera arm was left moving at 0.15 rad/s).
execute_process(COMMAND timeout --preserve-status -s INT 2.5 ${CLEARVIEW} run --robot sim --headless --quiet --set duration=10
                        --out ${OUT}/sim-interrupted RESULT_VARIABLE rc ERROR_VARIABLE err)
file(READ ${OUT}/sim-interrupted/summary.json summary)
string(REGEX MATCH "\"final_joint_speed\": ([-0-9.e]+)" m "${summary}")
set(speed "${CMAKE_MATCH_1}")  # (the if's MATCHES below sets CMAKE_MATCH_1 anew)
if(NOT rc EQUAL 1 OR NOT summary MATCHES "\"interrupted\": true" OR NOT speed LESS 0.001)
  message(FATAL_ERROR "run --robot sim, Ctrl-C: exit ${rc}, final joint speed ${speed}\n${err}")
endif()

# SIGHUP (a dropped SSH session) and SIGTERM do what Ctrl-C does (SIGHUP used to kill the run mid-motion).
foreach(sig HUP TERM)
  execute_process(COMMAND timeout --preserve-status -s ${sig} 2.5 ${CLEARVIEW} run --robot egm --egm.port_left 28811 --egm.port_right 28812
                          --egm.watchdog_ms 100 --headless --quiet --set duration=10 --out ${OUT}/sig${sig}
                  COMMAND ${CLEARVIEW} fake-egm --duration 30 --until-idle 1 --egm.port_left 28811 --egm.port_right 28812
                  RESULTS_VARIABLE rcs OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT EXISTS ${OUT}/sig${sig}/summary.json)
    message(FATAL_ERROR "SIG${sig}: no summary; exits ${rcs}\n${err}")
  endif()
  file(READ ${OUT}/sig${sig}/summary.json summary)
  if(NOT summary MATCHES "\"interrupted\": true" OR NOT EXISTS ${OUT}/sig${sig}/log.csv OR NOT rcs MATCHES "^1;")
    message(FATAL_ERROR "SIG${sig}: exits ${rcs}\n${summary}\n${err}")
  endif()
endforeach()

# The GUI under Xvfb: the camera view over the synthetic image, the live velocity plot, the keyboard master;
# the window grabbed from the X server must not be blank.
execute_process(COMMAND xvfb-run -a ${CLEARVIEW} run --robot sim --master keyboard --quiet --set duration=1.5
                        --set vision.source=rendered --out ${OUT}/gui --screenshot ${OUT}/gui/screenshot.png
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT EXISTS ${OUT}/gui/screenshot.png OR NOT out MATCHES "grey-level std [1-9][0-9]")
  message(FATAL_ERROR "GUI under Xvfb: exit ${rc}\n${out}\n${err}")
endif()
execute_process(COMMAND ${CLEARVIEW} run --robot sim --master keyboard --headless RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 2 OR NOT err MATCHES "keyboard needs the live window")
  message(FATAL_ERROR "keyboard without a window: exit ${rc}: ${err}")
endif()

# A camera source: a video file played as a live camera (its own capture thread, the tracker's thread, the
# loop polling), here the synthetic camera's images recorded by clearview sim.
execute_process(COMMAND ${CLEARVIEW} sim --headless --no-plots --quiet --out ${OUT}/record --set vision.source=rendered
                        --set duration=2 --record-camera ${OUT}/camera.avi RESULT_VARIABLE rc ERROR_VARIABLE err)
execute_process(COMMAND ${CLEARVIEW} run --robot sim --headless --quiet --set duration=1.5 --set vision.source=camera
                        --set vision.camera=${OUT}/camera.avi --out ${OUT}/camera
                RESULT_VARIABLE rc2 OUTPUT_VARIABLE out ERROR_VARIABLE err2)
file(READ ${OUT}/camera/summary.json summary)
string(REGEX MATCH "\"goal_seen_frames\": ([0-9]+)" m "${summary}")
if(NOT rc EQUAL 0 OR NOT rc2 EQUAL 0 OR NOT summary MATCHES "\"source\": \"camera\"" OR CMAKE_MATCH_1 LESS 15)
  message(FATAL_ERROR "camera source: exits ${rc} ${rc2}, goal seen in ${CMAKE_MATCH_1} frames\n${summary}\n${err}\n${err2}")
endif()
# The same with vision.propagation = exact: the camera's frames, stamped between ticks, are moved by the
# camera's poses interpolated at their stamps (CameraPoseHistory).
execute_process(COMMAND ${CLEARVIEW} run --robot sim --headless --quiet --set duration=1.5 --set vision.source=camera
                        --set vision.camera=${OUT}/camera.avi --set vision.propagation=exact --out ${OUT}/camera-exact
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
file(READ ${OUT}/camera-exact/summary.json summary)
string(REGEX MATCH "\"goal_seen_frames\": ([0-9]+)" m "${summary}")
if(NOT rc EQUAL 0 OR CMAKE_MATCH_1 LESS 15)
  message(FATAL_ERROR "camera source, exact propagation: exit ${rc}, goal seen in ${CMAKE_MATCH_1} frames\n${summary}\n${err}")
endif()
execute_process(COMMAND ${CLEARVIEW} run --robot sim --headless --set vision.source=camera
                        --set vision.camera=${OUT}/no-such.avi RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 1 OR NOT err MATCHES "camera '.*no-such.avi': cannot open it")
  message(FATAL_ERROR "missing camera: exit ${rc}: ${err}")
endif()
execute_process(COMMAND ${CLEARVIEW} run --robot sim --headless --master gamepad:3 RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 2 OR NOT err MATCHES "gamepad 3: not a game controller SDL knows")
  message(FATAL_ERROR "missing gamepad: exit ${rc}: ${err}")
endif()
execute_process(COMMAND ${CLEARVIEW} run --robot sim --headless --master spacemouse:${OUT}/no-daemon.sock
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 2 OR NOT err MATCHES "cannot connect to spacenavd at .*no-daemon.sock")
  message(FATAL_ERROR "missing spacenavd: exit ${rc}: ${err}")
endif()

# The Novint Falcon against the in-process emulator (there is no device here): the firmware loaded (a dummy
# blob, nothing of Novint's), homed, the emulated hand's moves drive the tool through the dead-man, the
# force within falcon.max_force, no fault.
execute_process(COMMAND ${CLEARVIEW} run --robot sim --headless --quiet --master falcon --falcon-emulator
                        --scenario ${DATA}/scenarios/reach-behind-low-box.ini
                        --falcon.max_force 3 --set duration=8 --out ${OUT}/falcon
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT EXISTS ${OUT}/falcon/summary.json)
  message(FATAL_ERROR "run --master falcon --falcon-emulator: exit ${rc}\n${out}\n${err}")
endif()
file(READ ${OUT}/falcon/summary.json summary)
string(JSON master GET "${summary}" master)
string(JSON fault TYPE "${summary}" master_fault)
string(JSON homed GET "${summary}" master_counters homed)
string(JSON packets GET "${summary}" master_counters packets)
string(JSON force GET "${summary}" master_counters max_force_n)
string(JSON rms GET "${summary}" master_tracking_rms)
# Commands of about 5 cm/s: a TCP that follows them tracks within 2 cm/s rms (0 would mean never enabled).
if(NOT master STREQUAL "falcon (emulated Falcon)" OR NOT fault STREQUAL "NULL" OR NOT homed EQUAL 1
   OR packets LESS 1000 OR force GREATER 3.001 OR NOT rms GREATER 0 OR rms GREATER 0.02
   OR NOT err MATCHES "falcon: loading the firmware")
  message(FATAL_ERROR "falcon emulator run: ${master}, fault ${fault}, homed ${homed}, ${packets} packets, "
                      "max force ${force} N, tracking rms ${rms} m/s\n${summary}\n${err}")
endif()
execute_process(COMMAND ${CLEARVIEW} run --robot sim --headless --master falcon RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 2 OR NOT err MATCHES "(falcon: cannot start libusb|falcon 0: no Novint Falcon \\(USB 0403:cb48\\) found)")
  message(FATAL_ERROR "no Falcon: exit ${rc}: ${err}")
endif()
execute_process(COMMAND ${CLEARVIEW} run --robot sim --headless --master falcon --falcon-emulator
                        --falcon.firmware ${OUT}/no-such-firmware.bin RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 2 OR NOT err MATCHES "falcon.firmware = .*no-such-firmware.bin: cannot read the file")
  message(FATAL_ERROR "missing firmware file: exit ${rc}: ${err}")
endif()
