# `clearview sweep --shard K/N` and `clearview sweep merge` (issue 34): a family of 24 cases run whole and in
# 1, 3 and 4 shards; each merge gives the single run's sweep.csv (wall times aside) and sweep.json. The merge
# refuses shards of another family, a shard named twice or twice present, missing shards (naming their
# cases), a shard cut short by Ctrl-C and one killed; bad --shard and --slurm arguments exit 2.
file(REMOVE_RECURSE ${OUT})
file(MAKE_DIRECTORY ${OUT})
set(family --scenario ${DATA}/scenarios/reach-behind-occluder.ini --scenario ${DATA}/scenarios/moving-occluder.ini
           --samples 24 --modes qp-fsm,qp-no-occlusion --set duration=14 --jobs 2 --quiet
           --vary occluder.position.x+=-0.01:0.01 --vary vision.noise_px=0:1)

function(sweep out)
  execute_process(COMMAND ${CLEARVIEW} sweep ${family} ${ARGN} --out ${out}
                  OUTPUT_VARIABLE o ERROR_VARIABLE e RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "sweep ${ARGN}: exit ${rc}\n${o}\n${e}")
  endif()
endfunction()

# sweep.csv without its wall-time column (the field before the quoted command).
function(rows_without_wall_time file var)
  file(READ ${file} text)
  string(REGEX REPLACE ",[^,\n]*,\"clearview sim" ",\"clearview sim" text "${text}")
  set(${var} "${text}" PARENT_SCOPE)
endfunction()

function(merge expected_rc out)
  execute_process(COMMAND ${CLEARVIEW} sweep merge ${out} ${ARGN}
                  OUTPUT_VARIABLE o ERROR_VARIABLE e RESULT_VARIABLE rc)
  if(NOT rc EQUAL expected_rc)
    message(FATAL_ERROR "merge ${ARGN}: exit ${rc}, expected ${expected_rc}\n${o}\n${e}")
  endif()
  set(merge_err "${e}" PARENT_SCOPE)
endfunction()

sweep(${OUT}/single)
rows_without_wall_time(${OUT}/single/sweep.csv single_rows)
file(READ ${OUT}/single/sweep.json single_json)
string(REGEX MATCHALL "\n" lines "${single_rows}")
list(LENGTH lines n)
string(JSON runs GET "${single_json}" modes qp-fsm runs)
if(NOT n EQUAL 49 OR runs LESS 10)
  message(FATAL_ERROR "the single run: ${n} lines in sweep.csv (expected 1 + 24 x 2), ${runs} qp-fsm runs")
endif()

foreach(shards 1 3 4)
  math(EXPR last "${shards} - 1")
  set(dirs)
  foreach(k RANGE ${last})
    sweep(${OUT}/of${shards}-${k} --shard ${k}/${shards})
    list(APPEND dirs ${OUT}/of${shards}-${k})
  endforeach()
  list(REVERSE dirs)  # the order of the folders does not matter
  merge(0 ${OUT}/merged${shards} ${dirs})
  rows_without_wall_time(${OUT}/merged${shards}/sweep.csv merged_rows)
  file(READ ${OUT}/merged${shards}/sweep.json merged_json)
  if(NOT merged_rows STREQUAL single_rows)
    message(FATAL_ERROR "${shards} shards: the merged sweep.csv differs from the single run's")
  endif()
  if(NOT merged_json STREQUAL single_json)
    message(FATAL_ERROR "${shards} shards: the merged sweep.json differs from the single run's:\n${merged_json}")
  endif()
  if(NOT EXISTS ${OUT}/merged${shards}/success.png)
    message(FATAL_ERROR "${shards} shards: no success.png")
  endif()
endforeach()

# A shard reads only its own cases: shard 1/3 holds 8 cases, each of index 1 modulo 3.
file(READ ${OUT}/of3-1/shard.json manifest)
string(JSON cases LENGTH "${manifest}" cases)
string(JSON index GET "${manifest}" cases 2 index)
string(JSON complete GET "${manifest}" complete)
if(NOT cases EQUAL 8 OR NOT index EQUAL 7 OR NOT complete STREQUAL "ON")
  message(FATAL_ERROR "shard 1/3's manifest: ${cases} cases, the third ${index}, complete ${complete}")
endif()

# Refusals, exit 2, naming the folders.
sweep(${OUT}/seed2-1 --shard 1/3 --seed 2)
merge(2 ${OUT}/bad ${OUT}/of3-0 ${OUT}/seed2-1 ${OUT}/of3-2)
if(NOT merge_err MATCHES "of3-0 and .*seed2-1 are shards of different families \\(seed: '1' against '2'\\)")
  message(FATAL_ERROR "another family: ${merge_err}")
endif()
merge(2 ${OUT}/bad ${OUT}/of3-0 ${OUT}/of3-1 ${OUT}/of3-2/../of3-1/ ${OUT}/of3-2)
if(NOT merge_err MATCHES "of3-2/../of3-1/ is named twice")
  message(FATAL_ERROR "a folder twice: ${merge_err}")
endif()
file(COPY ${OUT}/of3-1/ DESTINATION ${OUT}/copy-of-1)
merge(2 ${OUT}/bad ${OUT}/of3-0 ${OUT}/of3-1 ${OUT}/copy-of-1 ${OUT}/of3-2)
if(NOT merge_err MATCHES "of3-1 and .*copy-of-1 are both shard 1/3")
  message(FATAL_ERROR "a duplicated shard: ${merge_err}")
endif()
merge(2 ${OUT}/bad ${OUT}/of4-0 ${OUT}/of4-2)
if(NOT merge_err MATCHES "missing shards 1/4, 3/4 \\(cases 1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23\\)")
  message(FATAL_ERROR "missing shards: ${merge_err}")
endif()
merge(2 ${OUT}/bad ${OUT}/of3-0 ${OUT}/of4-1)
if(NOT merge_err MATCHES "of3-0 is shard 0/3 and .*of4-1 is shard 1/4")
  message(FATAL_ERROR "two splits: ${merge_err}")
endif()
merge(2 ${OUT}/bad ${OUT}/of3-0 ${OUT}/of3-1/cases)
if(NOT merge_err MATCHES "of3-1/cases: no shard.json")
  message(FATAL_ERROR "not a shard: ${merge_err}")
endif()
# A done run whose summary is gone.
file(COPY ${OUT}/of3-2/ DESTINATION ${OUT}/broken-2)
file(GLOB summaries ${OUT}/broken-2/cases/*/summary.json)
list(GET summaries 0 first_summary)
file(WRITE ${first_summary} "{\"scenario\": \"x\"}")
merge(2 ${OUT}/bad ${OUT}/of3-0 ${OUT}/of3-1 ${OUT}/broken-2)
if(NOT merge_err MATCHES "summary.json: key 'ticks'")
  message(FATAL_ERROR "a broken summary: ${merge_err}")
endif()

# Cut short: Ctrl-C (the shard says it was interrupted, exit 1) and SIGKILL (a killed job writes nothing
# more: its manifest still says it has begun). Each shard has about 35 s of runs on 2 cores (100 cases of
# 60 s), drawn in well under a second: the signal at 5 s finds it running on a slow or a fast machine.
set(long --scenario ${DATA}/scenarios/reach-behind-occluder.ini --samples 200 --set duration=60 --modes qp-fsm
         --jobs 2 --quiet)
execute_process(COMMAND timeout --preserve-status -s INT 5 ${CLEARVIEW} sweep ${long} --shard 1/2 --out ${OUT}/int-1
                RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE e)
merge(2 ${OUT}/bad ${OUT}/of3-0 ${OUT}/int-1)
if(NOT rc EQUAL 1 OR NOT merge_err MATCHES "int-1: shard 1/2 was cut short \\(interrupted\\): run it again with --shard 1/2")
  message(FATAL_ERROR "Ctrl-C: exit ${rc} ${e}, merge: ${merge_err}")
endif()
execute_process(COMMAND timeout -s KILL 5 ${CLEARVIEW} sweep ${long} --shard 0/2 --out ${OUT}/killed-0
                RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
merge(2 ${OUT}/bad ${OUT}/killed-0 ${OUT}/int-1)
if(NOT merge_err MATCHES "killed-0: shard 0/2 was cut short \\(killed, or still running\\)")
  message(FATAL_ERROR "killed (exit ${rc}): ${merge_err}")
endif()

# Bad arguments.
foreach(case "--shard|3/3|K '3' must be a whole number 0..2" "--shard|a/2|K 'a' must be" "--shard|1/0|expected K/N"
             "--shard|2|expected K/N" "--shard|slurm/4|SLURM_ARRAY_TASK_ID is not set" "--shard|30/40|has no case of the 24"
             "--slurm|0|--slurm 0: expected 1..24" "--slurm|25|--slurm 25: expected 1..24")
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 option)
  list(GET parts 1 value)
  list(GET parts 2 expected)
  execute_process(COMMAND ${CMAKE_COMMAND} -E env --unset=SLURM_ARRAY_TASK_ID
                          ${CLEARVIEW} sweep ${family} ${option} ${value} --out ${OUT}/bad-args
                  RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE e)
  if(NOT rc EQUAL 2 OR NOT e MATCHES "${expected}")
    message(FATAL_ERROR "${option} ${value}: exit ${rc}, expected '${expected}' in: ${e}")
  endif()
endforeach()
execute_process(COMMAND ${CMAKE_COMMAND} -E env SLURM_ARRAY_TASK_ID=x ${CLEARVIEW} sweep ${family} --shard slurm/4
                        --out ${OUT}/bad-args RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE e)
if(NOT rc EQUAL 2 OR NOT e MATCHES "SLURM_ARRAY_TASK_ID 'x' is not a task index 0..3")
  message(FATAL_ERROR "a bad task id: exit ${rc}: ${e}")
endif()
execute_process(COMMAND ${CLEARVIEW} sweep ${family} --slurm 4 --slurm-options "--time=5 short" --out ${OUT}/bad-args
                RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE e)
if(NOT rc EQUAL 2 OR NOT e MATCHES "'short' is not an sbatch option")
  message(FATAL_ERROR "--slurm-options: exit ${rc}: ${e}")
endif()

# --slurm without --submit writes the two scripts: the array over the shards, the merge after it.
execute_process(COMMAND ${CLEARVIEW} sweep ${family} --slurm 4 --slurm-options "--time=10 --partition=short"
                        --out ${OUT}/job RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE e)
file(READ ${OUT}/job/sweep.sbatch array)
file(READ ${OUT}/job/merge.sbatch merge_script)
if(NOT rc EQUAL 0 OR NOT array MATCHES "#SBATCH --array=0-3\n" OR NOT array MATCHES "#SBATCH --time=10\n#SBATCH --partition=short\n"
   OR NOT array MATCHES "--shard slurm/4 " OR array MATCHES "'--quiet'" OR NOT merge_script MATCHES "sweep merge '[^']*/job' '[^']*/job'/shard-\\{0..3\\}"
   OR NOT e MATCHES "afterok")
  message(FATAL_ERROR "--slurm 4: exit ${rc}: ${e}\n${array}\n${merge_script}")
endif()
