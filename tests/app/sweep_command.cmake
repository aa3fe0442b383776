# `clearview sweep`: bad --vary arguments exit 2 naming what is wrong; a small family runs and writes its
# report; a dry run classifies without running; Ctrl-C (SIGINT) writes what is done and exits 1.
set(scenarios --scenario ${DATA}/scenarios/reach-behind-occluder.ini --scenario ${DATA}/scenarios/moving-occluder.ini)
foreach(case "occluder.colour+=0:1|has no key 'occluder.colour'" "vision.noise_px=3:1|LO 3 is above HI 1"
             "operator.speed.x+=0:1|is not three numbers" "vision.noise_px=a:1|'a' is not a number"
             "occluder.position+=0:1|has several numbers")
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 spec)
  list(GET parts 1 expected)
  execute_process(COMMAND ${CLEARVIEW} sweep ${scenarios} --samples 2 --quiet --vary ${spec} --out ${OUT}-bad
                  OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
  if(NOT rc EQUAL 2 OR NOT err MATCHES "${expected}")
    message(FATAL_ERROR "--vary ${spec}: exit ${rc}, expected '${expected}' in: ${err}")
  endif()
endforeach()

execute_process(COMMAND ${CLEARVIEW} sweep ${scenarios} --samples 4 --modes qp-fsm,ibvs --jobs 2 --quiet
                        --set duration=4 --vary occluder.position.x+=-0.005:0.005 --vary vision.noise_px=0:1
                        --out ${OUT}
                OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT EXISTS ${OUT}/sweep.json OR NOT EXISTS ${OUT}/success.png)
  message(FATAL_ERROR "small sweep: exit ${rc}\n${out}\n${err}")
endif()
file(STRINGS ${OUT}/sweep.csv rows)
list(LENGTH rows n)
list(GET rows 0 header)
if(NOT n EQUAL 9 OR NOT header MATCHES "^case,scenario,mode,valid,invalid_reason,occluder.position.x\\+,vision.noise_px,done,success")
  message(FATAL_ERROR "sweep.csv: ${n} lines (expected 1 + 4 cases x 2 modes), header ${header}")
endif()
file(READ ${OUT}/sweep.json json)
string(JSON runs GET "${json}" modes qp-fsm runs)
string(JSON valid GET "${json}" valid_cases)
string(JSON contact GET "${json}" modes qp-fsm camera_contact_runs)
if(NOT runs EQUAL valid OR valid LESS 1 OR contact LESS 0)
  message(FATAL_ERROR "sweep.json: ${runs} qp-fsm runs for ${valid} valid cases\n${json}")
endif()

# Every row has the header's fields, those of the runs not done (empty) too: the quoted fields removed, the
# commas counted.
function(expect_rows_as_wide_as_the_header csv)
  file(STRINGS ${csv} rows)
  list(GET rows 0 header)
  string(REGEX MATCHALL "," commas "${header}")
  list(LENGTH commas width)
  set(not_done 0)
  foreach(row IN LISTS rows)
    string(REGEX REPLACE "\"[^\"]*\"" "" bare "${row}")
    string(REGEX MATCHALL "," commas "${bare}")
    list(LENGTH commas n)
    if(NOT n EQUAL width)
      message(FATAL_ERROR "${csv}: a row with ${n} separators, the header has ${width}: ${row}")
    endif()
    if(bare MATCHES "^[^,]*,[^,]*,[^,]*,1,[^,]*,.*,0,,")
      math(EXPR not_done "${not_done} + 1")
    endif()
  endforeach()
  set(not_done ${not_done} PARENT_SCOPE)
endfunction()
expect_rows_as_wide_as_the_header(${OUT}/sweep.csv)

# A box on the operator's path makes every case invalid: reported, not run.
execute_process(COMMAND ${CLEARVIEW} sweep --scenario ${DATA}/scenarios/reach-behind-occluder.ini --samples 3
                        --dry-run --quiet --set "occluder.position=0.42 0.23 0.06" --out ${OUT}-dry
                OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
file(READ ${OUT}-dry/sweep.json json)
string(JSON invalid GET "${json}" invalid_cases "operator path through the occluder")
if(NOT rc EQUAL 0 OR NOT invalid EQUAL 3)
  message(FATAL_ERROR "dry run: exit ${rc}, invalid ${invalid}\n${err}")
endif()

# Ctrl-C: the runs stop, the report of what was done is written, the exit code says it was interrupted.
execute_process(COMMAND timeout --preserve-status -s INT 3 ${CLEARVIEW} sweep ${scenarios} --samples 60 --jobs 2 --quiet
                        --out ${OUT}-int
                OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
if(NOT rc EQUAL 1 OR NOT err MATCHES "interrupted" OR NOT EXISTS ${OUT}-int/sweep.csv)
  message(FATAL_ERROR "Ctrl-C: exit ${rc}\n${err}")
endif()
expect_rows_as_wide_as_the_header(${OUT}-int/sweep.csv)
if(not_done LESS 1)
  message(FATAL_ERROR "Ctrl-C: no valid run left undone in ${OUT}-int/sweep.csv: the empty rows went unchecked")
endif()
