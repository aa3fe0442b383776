# `clearview sim`: a bad scenario key exits 2 naming file, key and value; a short run exits 0 and prints where
# the results are.
execute_process(COMMAND ${CLEARVIEW} sim --headless --quiet --set duration=abc OUTPUT_VARIABLE out ERROR_VARIABLE err
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 2 OR NOT err MATCHES "--set: duration = 'abc': 'abc' is not a number")
  message(FATAL_ERROR "bad value: exit ${rc}, message: ${err}")
endif()
execute_process(COMMAND ${CLEARVIEW} sim --scenario /nonexistent.ini OUTPUT_VARIABLE out ERROR_VARIABLE err
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 2 OR NOT err MATCHES "/nonexistent.ini: cannot open")
  message(FATAL_ERROR "missing scenario: exit ${rc}, message: ${err}")
endif()
execute_process(COMMAND ${CLEARVIEW} sim --headless --quiet --no-plots --out ${OUT} --set duration=2
                OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT out MATCHES "results in ${OUT}" OR NOT EXISTS ${OUT}/summary.json)
  message(FATAL_ERROR "short run: exit ${rc}\n${out}\n${err}")
endif()
