cmake_minimum_required(VERSION 3.25)
# The include check must fail on a tree that breaks an arrow (tracking including servo, core included as
# robots/core) and pass on the same tree without the bad lines.
set(tree ${OUT}/tree)
file(REMOVE_RECURSE ${tree})
file(MAKE_DIRECTORY ${tree}/docs ${tree}/tracking ${tree}/servo ${tree}/robots/core)
file(COPY ${SOURCE}/docs/architecture.md DESTINATION ${tree}/docs)
file(WRITE ${tree}/servo/ok.h "#include \"core/observation.h\"\n#include \"robots/robot.h\"\n")
file(WRITE ${tree}/tracking/bad.cpp "#include \"tracking/scene.h\"\n#include \"servo/controller.h\"\n")
file(WRITE ${tree}/robots/bad.h "#include \"robots/core/observation.h\"\n")
execute_process(COMMAND ${CMAKE_COMMAND} -DROOT=${tree} -P ${SOURCE}/tests/architecture.cmake
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0 OR NOT err MATCHES "tracking/bad.cpp: #include \"servo/controller.h\": tracking may not include servo"
   OR NOT err MATCHES "robots/bad.h: #include \"robots/core/observation.h\": core is included as")
  message(FATAL_ERROR "the include check let a broken tree pass (exit ${rc}):\n${out}\n${err}")
endif()
file(REMOVE ${tree}/tracking/bad.cpp ${tree}/robots/bad.h)
execute_process(COMMAND ${CMAKE_COMMAND} -DROOT=${tree} -P ${SOURCE}/tests/architecture.cmake
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the include check failed a tree that keeps the arrows:\n${out}\n${err}")
endif()
