# `cmake --install` into a temporary prefix, the prefix then moved elsewhere: the installed clearview finds
# its data relative to itself (no path of the source or build tree is compiled in) and runs a scenario from
# another directory, with CLEARVIEW_DATA unset.
file(REMOVE_RECURSE ${OUT})
file(MAKE_DIRECTORY ${OUT}/elsewhere)
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD} --prefix ${OUT}/prefix
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT EXISTS ${OUT}/prefix/bin/clearview
   OR NOT EXISTS ${OUT}/prefix/share/clearview/data/scenarios/reach-behind-occluder.ini)
  message(FATAL_ERROR "cmake --install: exit ${rc}\n${out}\n${err}")
endif()
# Out of reach of the source tree: the binary holds no path to the source or build tree's data (a debug
# or sanitizer build names its source files, which is not a way to find data).
file(STRINGS ${OUT}/prefix/bin/clearview baked REGEX "${SOURCE}/data|${BUILD}/data")
if(baked)
  message(FATAL_ERROR "the installed binary holds a path to the source or build tree's data: ${baked}")
endif()
file(RENAME ${OUT}/prefix ${OUT}/moved)
execute_process(COMMAND ${CMAKE_COMMAND} -E env --unset=CLEARVIEW_DATA
                        ${OUT}/moved/bin/clearview sim --headless --no-plots --set duration=1 --out run
                WORKING_DIRECTORY ${OUT}/elsewhere
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT EXISTS ${OUT}/elsewhere/run/summary.json)
  message(FATAL_ERROR "installed clearview sim: exit ${rc}\n${out}\n${err}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -E env --unset=CLEARVIEW_DATA ${OUT}/moved/bin/clearview sim --help
                WORKING_DIRECTORY ${OUT}/elsewhere OUTPUT_VARIABLE out)
if(NOT out MATCHES "${OUT}/moved/share/clearview/data/scenarios/reach-behind-occluder.ini")
  message(FATAL_ERROR "the installed clearview's default scenario is not its own:\n${out}")
endif()
# Without its data, it says where it looked.
file(RENAME ${OUT}/moved/share ${OUT}/share-away)
execute_process(COMMAND ${CMAKE_COMMAND} -E env --unset=CLEARVIEW_DATA
                        ${OUT}/moved/bin/clearview sim --headless --set duration=1 --out run2
                WORKING_DIRECTORY ${OUT}/elsewhere RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0 OR NOT err MATCHES "cannot find clearview's data .*set CLEARVIEW_DATA")
  message(FATAL_ERROR "clearview without its data: exit ${rc}\n${out}\n${err}")
endif()
