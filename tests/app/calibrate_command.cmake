# `clearview calibrate camera` on Debian's recorded dot-grid images (issue 33): the report per image and over
# all, the XML it writes read back by a run (camera.calibration), and the images' own model.
file(REMOVE_RECURSE ${OUT})
file(MAKE_DIRECTORY ${OUT})
execute_process(COMMAND ${CLEARVIEW} calibrate camera --input ${IMAGES}/calibration/grid36-%02d.pgm
                        --board dots:6x6:0.03 --out ${OUT}/grid36.xml --camera-name grid36
                OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT out MATCHES "grid36-04.pgm: RMS 0\\.[0-3][0-9]* px" OR NOT out MATCHES "4 of 4 images used"
   OR NOT EXISTS ${OUT}/grid36.xml)
  message(FATAL_ERROR "calibrate camera on grid36: exit ${rc}\n${out}\n${err}")
endif()
# The focal length ViSP's own calibration tools give these images is about 550 px; the principal point near
# the image's centre.
if(NOT out MATCHES "without distortion: px 5[45][0-9]\\.[0-9]+  py 54[0-9]\\.[0-9]+  u0 3[01][0-9]\\.")
  message(FATAL_ERROR "calibrate camera: unexpected intrinsics\n${out}")
endif()
execute_process(COMMAND ${CLEARVIEW} sim --headless --quiet --no-plots --out ${OUT}/run --set duration=0.2
                        --set camera.calibration=${OUT}/grid36.xml --set camera.name=grid36
                OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "a run with the calibrated camera: exit ${rc}\n${out}\n${err}")
endif()

# `clearview calibrate hand-eye --robot sim` with the simulated camera 8 mm and 3 degrees off the robot
# file's mount and the table 4 mm above the scenario's: the mount recovered (the line against the simulated camera), the mount file and the pairs
# written; the pairs solved again offline give the same mount; a run reads the mount file.
execute_process(COMMAND ${CLEARVIEW} calibrate hand-eye --robot sim --quiet --mount-error "0.005 -0.004 0.005 2 -1.5 1.5"
                        --table-offset 0.004 --out ${OUT}/mount.ini --save-pairs ${OUT}/pairs.csv
                OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT out MATCHES "against the simulated camera: 0\\.[0-9]+ mm, 0\\.0[0-9]+ deg; table -?0\\.[0-9]+ mm"
   OR NOT EXISTS ${OUT}/mount.ini OR NOT EXISTS ${OUT}/pairs.csv)
  message(FATAL_ERROR "calibrate hand-eye --robot sim: exit ${rc}\n${out}\n${err}")
endif()
string(REGEX MATCH "eMc: [^\n]*" emc_sim "${out}")
execute_process(COMMAND ${CLEARVIEW} calibrate hand-eye --pairs ${OUT}/pairs.csv
                OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
string(REGEX MATCH "eMc: [^\n]*" emc_offline "${out}")
if(NOT rc EQUAL 0 OR NOT emc_offline STREQUAL emc_sim)
  message(FATAL_ERROR "calibrate hand-eye --pairs: exit ${rc}, '${emc_offline}' against '${emc_sim}'\n${err}")
endif()
execute_process(COMMAND ${CLEARVIEW} sim --headless --quiet --no-plots --out ${OUT}/run-mount --set duration=0.2
                        --set camera.mount=${OUT}/mount.ini
                OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "a run with camera.mount: exit ${rc}\n${out}\n${err}")
endif()

# The simulated world with that mount error (camera.mount_error) and that table (world.table_offset): the
# objects measured where the robot file's mount puts them are off by about a centimetre and the table the
# collision constraint keeps the robot off is 4 mm low; with the calibrated mount file (camera.mount) the
# objects are where they are, within 1.5 mm at the median (summary.json vision.object_position_error_m),
# and the table within 1 mm (table_height_error_m).
foreach(run uncalibrated calibrated)
  set(extra)
  if(run STREQUAL calibrated)
    set(extra --set camera.mount=${OUT}/mount.ini)
  endif()
  execute_process(COMMAND ${CLEARVIEW} sim --headless --quiet --no-plots --out ${OUT}/world-${run} --set duration=5
                          "--set=camera.mount_error=0.005 -0.004 0.005 2 -1.5 1.5" --set world.table_offset=0.004
                          ${extra}
                  OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "sim with camera.mount_error (${run}): exit ${rc}\n${out}\n${err}")
  endif()
  file(READ ${OUT}/world-${run}/summary.json summary)
  string(JSON p50_${run} GET "${summary}" vision object_position_error_m p50)
  string(JSON table_${run} GET "${summary}" table_height_error_m)
endforeach()
if(NOT table_uncalibrated LESS -0.0039 OR NOT table_uncalibrated GREATER -0.0041 OR NOT table_calibrated LESS 0.001
   OR NOT table_calibrated GREATER -0.001)
  message(FATAL_ERROR "table_height_error_m: ${table_uncalibrated} m with the scenario's table (expected -0.004), "
                      "${table_calibrated} m with the calibrated one (expected within 1 mm)")
endif()
if(NOT p50_uncalibrated GREATER 0.005 OR NOT p50_calibrated LESS 0.0015)
  message(FATAL_ERROR "object_position_error_m p50: ${p50_uncalibrated} m with the robot file's mount (expected "
                      "> 5 mm), ${p50_calibrated} m with the calibrated one (expected < 1.5 mm)")
endif()
message(STATUS "object position p50: ${p50_uncalibrated} m uncalibrated, ${p50_calibrated} m calibrated")
