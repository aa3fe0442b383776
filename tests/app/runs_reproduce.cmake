# A run is reproduced exactly: every shipped scenario twice with one build gives the same log.csv and
# summary.json, timings aside (tests/app/compare_runs.sh, the comparer of two builds for changes meant to
# change no result). The referee works on the outputs' thread: a race there would show here. And the
# comparer tells runs apart: a build that tracks the master with another weight differs on every scenario.
file(REMOVE_RECURSE ${OUT})
file(MAKE_DIRECTORY ${OUT})
execute_process(COMMAND sh ${SCRIPT} ${CLEARVIEW} ${CLEARVIEW} ${OUT}/same ${DATA}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(REGEX MATCHALL ": the same" same "${out}")
list(LENGTH same n)
if(NOT rc EQUAL 0 OR n LESS 8)
  message(FATAL_ERROR "one build twice: exit ${rc}, ${n} scenarios the same\n${out}\n${err}")
endif()
file(WRITE ${OUT}/other-weight.sh "#!/bin/sh\nexec '${CLEARVIEW}' \"$@\" --set controller.weight_tracking=2\n")
file(CHMOD ${OUT}/other-weight.sh PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE)
execute_process(COMMAND sh ${SCRIPT} ${CLEARVIEW} ${OUT}/other-weight.sh ${OUT}/other ${DATA}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(REGEX MATCHALL "log differs" differ "${err}")
list(LENGTH differ n)
if(NOT rc EQUAL 1 OR n LESS 8)
  message(FATAL_ERROR "another master-tracking weight: exit ${rc}, ${n} scenarios told apart\n${out}\n${err}")
endif()
