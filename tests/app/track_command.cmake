# `clearview track` on Debian's recorded AprilTag.pgm: a single image, then a 3-frame image sequence (printf
# pattern) with annotated frames; a bad --scene exits 2 with a message naming it. Then a scene file on the
# raw images the simulator's synthetic camera recorded (clearview sim --record-camera), with the overlay
# video of the same run (--record).
set(IMG ${IMAGES}/AprilTag/AprilTag.pgm)
file(MAKE_DIRECTORY ${OUT})
execute_process(COMMAND ${CLEARVIEW} track --input ${IMG} --camera ${DATA}/cameras/visp-images-apriltag.xml
                        --scene 36h11:0.053 --out ${OUT}/single.csv --annotate ${OUT}/single.png
                RESULT_VARIABLE rc ERROR_VARIABLE err)
file(STRINGS ${OUT}/single.csv rows REGEX ",1,")
list(LENGTH rows n)
if(NOT rc EQUAL 0 OR NOT n EQUAL 12 OR NOT EXISTS ${OUT}/single.png)
  message(FATAL_ERROR "single image: exit ${rc}, ${n} detections (expected 12)\n${err}")
endif()
file(MAKE_DIRECTORY ${OUT}/seq ${OUT}/annotated)
foreach(i 1 2 3)
  file(COPY_FILE ${IMG} ${OUT}/seq/frame000${i}.pgm)
endforeach()
execute_process(COMMAND ${CLEARVIEW} track --input ${OUT}/seq/frame%04d.pgm
                        --camera ${DATA}/cameras/visp-images-apriltag.xml --scene 36h11:0.053 --out ${OUT}/seq.csv
                        --annotate ${OUT}/annotated/frame%04d.png
                RESULT_VARIABLE rc ERROR_VARIABLE err)
file(STRINGS ${OUT}/seq.csv rows REGEX ",1,")
list(LENGTH rows n)
if(NOT rc EQUAL 0 OR NOT n EQUAL 36 OR NOT err MATCHES "frame 3 / 3")
  message(FATAL_ERROR "sequence: exit ${rc}, ${n} detections (expected 36)\n${err}")
endif()
# Every frame exactly once: a blank first frame, then the sheet twice (reading frame 0 twice and never the
# last gave 12 detections), then a gap before frame 5, which is reported (exit 1) and does not end the
# sequence.
file(MAKE_DIRECTORY ${OUT}/gap)
string(REPEAT "A" 307200 grey)  # 640 x 480 pixels of grey 65
file(WRITE ${OUT}/gap/frame0001.pgm "P5\n640 480\n255\n${grey}")
execute_process(COMMAND ${CMAKE_COMMAND} -E copy ${IMG} ${OUT}/gap/frame0002.pgm)
execute_process(COMMAND ${CMAKE_COMMAND} -E copy ${IMG} ${OUT}/gap/frame0003.pgm)
execute_process(COMMAND ${CMAKE_COMMAND} -E copy ${IMG} ${OUT}/gap/frame0005.pgm)
execute_process(COMMAND ${CLEARVIEW} track --input ${OUT}/gap/frame%04d.pgm --quiet
                        --camera ${DATA}/cameras/visp-images-apriltag.xml --scene 36h11:0.053 --out ${OUT}/gap.csv
                RESULT_VARIABLE rc ERROR_VARIABLE err)
file(STRINGS ${OUT}/gap.csv rows REGEX ",1,")
list(LENGTH rows n)
file(STRINGS ${OUT}/gap.csv blank REGEX "^0,.*,0,")
if(NOT rc EQUAL 1 OR NOT n EQUAL 36 OR NOT blank OR NOT err MATCHES "frame 4 cannot be read"
   OR NOT err MATCHES "4 frames \\(1 missing\\)")
  message(FATAL_ERROR "sequence with a blank first frame and a gap: exit ${rc}, ${n} detections (expected 36)\n${err}")
endif()
execute_process(COMMAND ${CLEARVIEW} track --input ${IMG} --camera ${DATA}/cameras/visp-images-apriltag.xml
                        --scene 36h11 RESULT_VARIABLE rc ERROR_VARIABLE err OUTPUT_QUIET)
if(NOT rc EQUAL 2 OR NOT err MATCHES "--scene '36h11': expected a scene file")
  message(FATAL_ERROR "bad scene: exit ${rc}: ${err}")
endif()

# The synthetic camera's images of 1.5 s of reach-behind-low-box, tracked offline with its scene file.
file(REMOVE_RECURSE ${OUT}/sim)
file(MAKE_DIRECTORY ${OUT}/sim/raw ${OUT}/sim/tracked)
execute_process(COMMAND ${CLEARVIEW} sim --headless --no-plots --quiet --out ${OUT}/sim --set vision.source=rendered
                        --scenario ${DATA}/scenarios/reach-behind-low-box.ini
                        --set duration=1.5 --record-camera ${OUT}/sim/raw/cam%04d.png --record ${OUT}/sim/view.avi
                RESULT_VARIABLE rc ERROR_VARIABLE err OUTPUT_QUIET)
# The same images as a video file (MJPG through OpenCV), for the video input path.
execute_process(COMMAND ${CLEARVIEW} sim --headless --no-plots --quiet --out ${OUT}/sim-video
                        --scenario ${DATA}/scenarios/reach-behind-low-box.ini
                        --set vision.source=rendered --set duration=1.5 --record-camera ${OUT}/sim/camera.avi
                RESULT_VARIABLE rc2 ERROR_VARIABLE err2 OUTPUT_QUIET)
if(NOT rc2 EQUAL 0 OR NOT EXISTS ${OUT}/sim/camera.avi)
  message(FATAL_ERROR "sim --record-camera camera.avi: exit ${rc2}\n${err2}")
endif()
file(GLOB raw ${OUT}/sim/raw/cam*.png)
list(LENGTH raw nraw)
if(NOT rc EQUAL 0 OR NOT nraw EQUAL 30 OR NOT EXISTS ${OUT}/sim/view.avi)
  message(FATAL_ERROR "sim --record-camera: exit ${rc}, ${nraw} raw frames (expected 30)\n${err}")
endif()
file(SIZE ${OUT}/sim/view.avi avi_size)
if(avi_size LESS 100000)
  message(FATAL_ERROR "sim --record: ${OUT}/sim/view.avi has only ${avi_size} bytes")
endif()
execute_process(COMMAND ${CLEARVIEW} track --input ${OUT}/sim/raw/cam%04d.png --camera ${DATA}/cameras/webcam-640x480.xml
                        --scene ${DATA}/scenes/tabletop.json --out ${OUT}/sim/poses.csv
                        --annotate ${OUT}/sim/tracked/frame%04d.png
                RESULT_VARIABLE rc ERROR_VARIABLE err)
file(STRINGS ${OUT}/sim/poses.csv goal REGEX ",goal,1,")
file(STRINGS ${OUT}/sim/poses.csv occluder REGEX ",occluder,1,")
file(GLOB tracked ${OUT}/sim/tracked/frame*.png)
list(LENGTH goal ngoal)
list(LENGTH occluder nocc)
list(LENGTH tracked ntracked)
if(NOT rc EQUAL 0 OR NOT ngoal EQUAL 30 OR NOT nocc EQUAL 30 OR NOT ntracked EQUAL 30 OR NOT err MATCHES "frame 30 / 30")
  message(FATAL_ERROR "track --scene: exit ${rc}, goal in ${ngoal} and occluder in ${nocc} of 30 frames, "
                      "${ntracked} annotated\n${err}")
endif()
execute_process(COMMAND ${CLEARVIEW} track --input ${OUT}/sim/camera.avi --camera ${DATA}/cameras/webcam-640x480.xml
                        --scene ${DATA}/scenes/tabletop.json --out ${OUT}/sim/video-poses.csv
                        --annotate ${OUT}/sim/video-tracked.avi
                RESULT_VARIABLE rc ERROR_VARIABLE err)
file(STRINGS ${OUT}/sim/video-poses.csv goal REGEX ",goal,1,")
list(LENGTH goal ngoal)
if(NOT rc EQUAL 0 OR ngoal LESS 28 OR NOT EXISTS ${OUT}/sim/video-tracked.avi)
  message(FATAL_ERROR "track on a video file: exit ${rc}, goal in ${ngoal} of 30 frames\n${err}")
endif()
file(WRITE ${OUT}/bad-scene.json "{\"objects\": [{\"name\": \"g\", \"role\": \"goal\", \"model\": \"box.cao\"}]}")
execute_process(COMMAND ${CLEARVIEW} track --input ${IMG} --camera ${DATA}/cameras/visp-images-apriltag.xml
                        --scene ${OUT}/bad-scene.json RESULT_VARIABLE rc ERROR_VARIABLE err OUTPUT_QUIET)
if(NOT rc EQUAL 2 OR NOT err MATCHES "bad-scene.json: objects\\[0\\].model")
  message(FATAL_ERROR "bad scene file: exit ${rc}: ${err}")
endif()
execute_process(COMMAND ${CLEARVIEW} track --input ${IMG} --camera ${DATA}/cameras/visp-images-apriltag.xml
                        --scene ${DATA}/scenes/tabletop.json --model-tracking mbt
                RESULT_VARIABLE rc ERROR_VARIABLE err OUTPUT_QUIET)
if(NOT rc EQUAL 2 OR NOT err MATCHES "--model-tracking 'mbt'")
  message(FATAL_ERROR "bad --model-tracking: exit ${rc}: ${err}")
endif()
