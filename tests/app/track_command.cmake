# `clearview track` on Debian's recorded AprilTag.pgm: a single image, then a 3-frame image sequence (printf
# pattern) with annotated frames; a bad --scene exits 2 with a message naming it.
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
execute_process(COMMAND ${CLEARVIEW} track --input ${IMG} --camera ${DATA}/cameras/visp-images-apriltag.xml
                        --scene 36h11 RESULT_VARIABLE rc ERROR_VARIABLE err OUTPUT_QUIET)
if(NOT rc EQUAL 2 OR NOT err MATCHES "--scene '36h11': expected FAMILY:SIZE")
  message(FATAL_ERROR "bad scene: exit ${rc}: ${err}")
endif()
