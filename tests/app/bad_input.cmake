# Bad input is refused before anything runs (exit 2, naming the file, key and value); outputs that cannot be
# written fail the command (exit 1, naming the path) instead of being claimed. Each case once crashed,
# hung or exited 0 (issue 12).
file(REMOVE_RECURSE ${OUT})
file(MAKE_DIRECTORY ${OUT})
set(IMG ${IMAGES}/AprilTag/AprilTag.pgm)
set(SHEET_CAMERA ${DATA}/cameras/visp-images-apriltag.xml)

# expect(<exit code> <regex of stderr> <clearview arguments>...); a command that hangs fails after 120 s.
function(expect code regex)
  execute_process(COMMAND ${CLEARVIEW} ${ARGN} OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc
                  TIMEOUT 120)
  if(NOT rc STREQUAL "${code}" OR NOT err MATCHES "${regex}")
    message(FATAL_ERROR "clearview ${ARGN}\n  expected exit ${code} and a message matching '${regex}'\n"
                        "  got exit ${rc}: ${err}")
  endif()
endfunction()

# Camera calibrations with a zero, a non-finite focal length, and image sizes out of range.
file(READ ${DATA}/cameras/webcam-640x480.xml webcam)
string(REPLACE "<px>554.3</px>" "<px>0</px>" zero "${webcam}")
string(REPLACE "<py>554.3</py>" "<py>0</py>" zero "${zero}")
file(WRITE ${OUT}/px-zero.xml "${zero}")
string(REPLACE "<px>554.3</px>" "<px>nan</px>" nan "${webcam}")
file(WRITE ${OUT}/px-nan.xml "${nan}")
string(REPLACE "<image_width>640</image_width>" "<image_width>65536</image_width>" huge "${webcam}")
file(WRITE ${OUT}/huge.xml "${huge}")
string(REPLACE "<image_width>640</image_width><image_height>480</image_height>" "" tiny "${webcam}")
string(REPLACE "<image_width>640</image_width>" "<image_width>2</image_width>" tiny "${webcam}")
string(REPLACE "<image_height>480</image_height>" "<image_height>2</image_height>" tiny "${tiny}")
file(WRITE ${OUT}/tiny.xml "${tiny}")
set(SIM sim --headless --quiet --no-plots --out ${OUT}/run --set duration=0.2)
expect(2 "px-zero.xml: camera 'webcam': px = '0': must be a focal length in pixels, in \\[1, 100000\\]" ${SIM}
       --set camera.calibration=${OUT}/px-zero.xml)
expect(2 "px-nan.xml: camera 'webcam': px = 'nan': expected a finite number" ${SIM}
       --set camera.calibration=${OUT}/px-nan.xml)
expect(2 "huge.xml: camera 'webcam': image_width x image_height = 65536 x 480: each side must be 64..8192" ${SIM}
       --set camera.calibration=${OUT}/huge.xml --set vision.source=rendered)
expect(2 "tiny.xml: camera 'webcam': image_width x image_height = 2 x 2" ${SIM}
       --set camera.calibration=${OUT}/tiny.xml --set vision.source=rendered)
expect(2 "px-zero.xml: camera 'webcam': px = '0'" track --input ${IMG} --camera ${OUT}/px-zero.xml
       --scene 36h11:0.053)
# An image whose size is not the calibration's (a 2x2 image crashed the detector).
file(WRITE ${OUT}/tiny.pgm "P5\n2 2\n255\n")
file(APPEND ${OUT}/tiny.pgm "abcd")
expect(2 "tiny.pgm: images of 2 x 2 px, but camera 'apriltag-sample' of .*visp-images-apriltag.xml is calibrated for 640 x 480"
       track --input ${OUT}/tiny.pgm --camera ${SHEET_CAMERA} --camera-name apriltag-sample --scene 36h11:0.053)

# Output names are printf formats for ViSP's video writer: one %0Nd at most, nothing else.
expect(2 "--record 'r%s.png': only a frame number such as %04d may follow a %" ${SIM} --record r%s.png)
expect(2 "--record 'r%n.png'" ${SIM} --record r%n.png)
expect(2 "--record-camera 'c%04d%04d.png': at most one frame number" ${SIM} --set vision.source=rendered
       --record-camera c%04d%04d.png)
expect(2 "--annotate 'a%x.png': only a frame number" track --input ${IMG} --camera ${SHEET_CAMERA}
       --scene 36h11:0.053 --annotate a%x.png)
expect(2 "--record '${OUT}/nodir/x%04d.png': the directory ${OUT}/nodir does not exist" ${SIM}
       --record ${OUT}/nodir/x%04d.png)
# Outputs that cannot be written: exit 1 naming the path, nothing claimed.
expect(1 "/proc/clearview-run: cannot create the output directory" sim --headless --quiet --no-plots
       --out /proc/clearview-run --set duration=0.2)
expect(1 "/proc/clearview-sweep: cannot create the output directory" sweep --config
       ${DATA}/sweeps/around-occluder.ini --samples 2 --quiet --out /proc/clearview-sweep)
expect(1 "/proc/x.png: was not written" track --input ${IMG} --camera ${SHEET_CAMERA} --scene 36h11:0.053
       --annotate /proc/x.png)
expect(1 "/proc/poses.csv: cannot write" track --input ${IMG} --camera ${SHEET_CAMERA} --scene 36h11:0.053
       --out /proc/poses.csv)

# Scenario keys checked at load with the key's name: joint limits, files that must exist.
expect(2 "robot.q_camera = '9 0 0 0 0 0 0': joint 1 = 9 rad is outside its limits" ${SIM}
       "--set" "robot.q_camera=9 0 0 0 0 0 0")
expect(2 "robot.model = '/nonexistent.urdf': /nonexistent.urdf: no such robot model file" ${SIM}
       --set robot.model=/nonexistent.urdf)
expect(2 "operator.replay = '/nonexistent.csv': /nonexistent.csv: no such master recording" ${SIM}
       --set operator.replay=/nonexistent.csv)
# Rendered vision with a box the default scene does not have (said "missing key 'vision.scene'"), on a
# scenario that names no scene file.
expect(2 "vision.scene \\(default\\): the occluder 'occluder' of .*tabletop.json .* is not the scenario's occluder \\(occluder.model scaled by --set: occluder.size = '0.06 0.06 0.12'\\)"
       ${SIM} --scenario ${DATA}/scenarios/reach-behind-low-box.ini --set vision.source=rendered
       "--set" "occluder.size=0.06 0.06 0.12")
expect(2 "command line: egm.host = '300.1.1.1': expected an IPv4 address" run --headless --robot egm --egm-host 300.1.1.1)

# A scene with a tag id beyond its family (4294967296 became tag 0), and a number out of range.
file(READ ${DATA}/scenes/tabletop.json scene)
string(REPLACE "../objects/" "${DATA}/objects/" scene "${scene}")
string(REPLACE "{\"id\": 0," "{\"id\": 4294967296," big_id "${scene}")
file(WRITE ${OUT}/big-id.json "${big_id}")
expect(2 "big-id.json: objects\\[0\\].tags\\[0\\].id = 4294967296: expected a tag id of family 36h11, 0..586" ${SIM}
       --set vision.source=rendered --set vision.scene=${OUT}/big-id.json)
string(REPLACE "\"size\": 0.03," "\"size\": 1e999," huge_number "${scene}")
file(WRITE ${OUT}/huge-number.json "${huge_number}")
expect(2 "huge-number.json: not valid JSON" track --input ${IMG} --camera ${SHEET_CAMERA}
       --scene ${OUT}/huge-number.json)

# A real robot runs with every safety layer on (issue 27): the ablations are refused on it, naming the key
# and --unsafe; with --unsafe the run goes on to wait for the robot (here none answers on these ports).
expect(2 "controller.collision = off: .*refused on the robot \\(--robot egm\\) unless --unsafe is given"
       run --robot egm --headless --quiet --set controller.collision=off)
expect(2 "controller.mode = ibvs: the IBVS baseline has no constraints.*unless --unsafe is given"
       run --robot egm --headless --quiet --set controller.mode=ibvs)
expect(1 "no EGM session on both arms within 0.2 s" run --robot egm --headless --quiet --unsafe
       --set controller.collision=off --egm.connect_s 0.2 --egm.port_left 16611 --egm.port_right 16612
       --out ${OUT}/unsafe-run)

# Issue 29. Joints that form a loop (the walk up the chain hung for ever, its memory growing).
file(READ ${DATA}/robots/yumi.urdf urdf)
string(REPLACE "<parent link=\"yumi_link_1_r\"/>\n    <child link=\"yumi_link_2_r\"/>"
               "<parent link=\"yumi_link_3_r\"/>\n    <child link=\"yumi_link_2_r\"/>" loop "${urdf}")
if(loop STREQUAL urdf)
  message(FATAL_ERROR "the URDF's joint yumi_joint_2_r was not found to be put on a loop")
endif()
file(WRITE ${OUT}/loop.urdf "${loop}")
file(READ ${DATA}/robots/yumi.ini robot)
string(REPLACE "urdf = yumi.urdf" "urdf = loop.urdf" robot "${robot}")
file(WRITE ${OUT}/loop.ini "${robot}")
expect(2 "loop.ini: right.tool0_link = 'yumi_tool0_r': the URDF's joints above it form a loop \\(link 'yumi_link_[23]_r' is its own ancestor" model --robot ${OUT}/loop.ini)
# A scene nested 60 000 levels deep: its value was quoted whole, recursively (a stack overflow).
string(REPEAT "[" 60000 open)
string(REPEAT "]" 60000 close)
file(WRITE ${OUT}/deep.json "${open}${close}")
expect(2 "deep.json: \\(top level\\) = \\[\\[\\[\\[\\.\\.\\.\\]\\]\\]\\]: expected an object" track --input ${IMG}
       --camera ${SHEET_CAMERA} --scene ${OUT}/deep.json)
# A recording no writer knows: refused before the run (it aborted, the output thread's exception
# escaping while the recording was abandoned).
expect(2 "--record 'v.xyz': a video \\(.avi, .mp4" ${SIM} --record v.xyz)
expect(2 "--annotate 'a.xyz': an image \\(.png, .jpg, .pgm, .ppm\\) or a video" track --input ${IMG}
       --camera ${SHEET_CAMERA} --scene 36h11:0.053 --annotate a.xyz)
expect(2 "--record-camera 'c%04d.xyz': an image sequence is written as .png" ${SIM} --set vision.source=rendered
       --record-camera c%04d.xyz)
# An MCAP file (issue 32) not named .mcap, or in a folder that does not exist; a sweep's case out of range.
expect(2 "--mcap 'run.json': an MCAP file's name ends in .mcap" ${SIM} --mcap run.json)
expect(2 "--mcap '${OUT}/nowhere/run.mcap': the directory ${OUT}/nowhere does not exist" ${SIM}
       --mcap ${OUT}/nowhere/run.mcap)
expect(2 "command line: mcap = 'r.txt': an MCAP file's name ends in .mcap" run --headless --robot sim --mcap r.txt)
expect(2 "--mcap-case 5: expected a case index 0..1" sweep --samples 2 --mcap-case 5 --dry-run
       --out ${OUT}/sweep-mcap)
# Camera calibration (issue 33): a board not found, too few views, a bad board specification, no input.
expect(2 "1 view with the board found: at least 3 are needed.*not found in ${IMAGES}/AprilTag/AprilTag.pgm"
       calibrate camera --input ${IMAGES}/calibration/grid36-01.pgm --input ${IMAGES}/AprilTag/AprilTag.pgm
       --board dots:6x6:0.03)
expect(2 "board 'dots:6x6': expected KIND:COLSxROWS:SPACING" calibrate camera --input ${IMAGES}/calibration/grid36-01.pgm
       --board dots:6x6)
expect(2 "--input ${OUT}/none-%02d.pgm: no image of this pattern exists" calibrate camera --input ${OUT}/none-%02d.pgm
       --board dots:6x6:0.03)
expect(2 "unknown target 'hand'" calibrate hand)
expect(2 "--robot kuka: expected sim or egm" calibrate hand-eye --robot kuka)
expect(2 "--camera live: only rendered so far" calibrate hand-eye --robot egm --camera live)
expect(2 "give --robot sim \\(take the poses\\) or --pairs FILE" calibrate hand-eye)
expect(2 "--poses 2: expected 3..100" calibrate hand-eye --robot sim --poses 2)
expect(2 "--mount-error '1 2': expected six numbers" calibrate hand-eye --robot sim --mount-error "1 2")
file(WRITE ${OUT}/pairs-bad.csv "bMe_tx,bMe_ty,bMe_tz,bMe_tux,bMe_tuy,bMe_tuz,cMo_tx,cMo_ty,cMo_tz,cMo_tux,cMo_tuy,cMo_tuz\n1,2,3\n")
expect(2 "pairs-bad.csv: line 2: expected 12 numbers" calibrate hand-eye --pairs ${OUT}/pairs-bad.csv)
file(WRITE ${OUT}/mount-bad.ini "camera.lMc = \"0 0 0 0 0 0\"\ntable.hieght = 0\n")
expect(2 "mount-bad.ini: unknown key 'table.hieght'" ${SIM} --set camera.mount=${OUT}/mount-bad.ini)
file(WRITE ${OUT}/mount-short.ini "camera.lMc = \"0 0 0\"\n")
expect(2 "camera.lMc.*expected six numbers" ${SIM} --set camera.mount=${OUT}/mount-short.ini)
expect(2 "camera.mount_error = '0.5 0 0 0 0 0'.*at most 0.1 m" ${SIM} "--set=camera.mount_error=0.5 0 0 0 0 0")
expect(2 "camera.mount_error moves the simulated camera" run --headless --robot egm
       "--set=camera.mount_error=0.001 0 0 0 0 0")
expect(2 "world.table_offset = '0.2'.*\\[-0.05, 0.05\\]" ${SIM} --set world.table_offset=0.2)
expect(2 "world.table_offset moves the simulated table" run --headless --robot egm --set world.table_offset=0.003)
# One that cannot be written: the run ends at once, the robot brought to rest, log.csv and summary.json
# whole with the cause, exit 1.
file(REMOVE_RECURSE ${OUT}/unwritable)
expect(1 "/proc/clearview-v.avi: cannot write the recording" sim --headless --quiet --no-plots
       --out ${OUT}/unwritable --set duration=1 --record /proc/clearview-v.avi)
file(READ ${OUT}/unwritable/summary.json summary)
if(NOT summary MATCHES "\"failure\": \"[^\"]*/proc/clearview-v.avi: cannot write the recording")
  message(FATAL_ERROR "summary.json does not name the failure:\n${summary}")
endif()
file(STRINGS ${OUT}/unwritable/log.csv rows)
list(LENGTH rows row_count)
if(row_count LESS 2)
  message(FATAL_ERROR "log.csv kept no row of the failed run")
endif()
# One key set twice on the command line (the last won, where a file setting a key twice is refused).
expect(2 "--set vision.noise_px is given twice \\('1', then '2'\\)" ${SIM} --set vision.noise_px=1
       --set vision.noise_px=2)
expect(2 "--set seed is given twice" sweep --config ${DATA}/sweeps/around-occluder.ini --samples 2 --dry-run
       --set seed=1 --set seed=2 --out ${OUT}/sweep-twice)
# Numbers are decimal: strtod read 0x1e as 30.
expect(2 "vision.noise_px = .0x1e." ${SIM} --set vision.noise_px=0x1e)
# A sweep's size is checked before any case is drawn (100 000 000 ran without bound), its seed is a
# whole number (-1 was taken), and a mode named twice would run every case twice.
expect(2 "--samples must be 1..1000000 \\(got 100000000\\)" sweep --samples 100000000 --dry-run --out ${OUT}/sweep-big)
# One process draws at most 20 000 cases (a minute and a few hundred MB); more go into shards.
expect(2 "--samples 100000 gives 50000 cases to this process, more than 20000: split the family" sweep --samples 100000 --shard 1/2 --dry-run
       --out ${OUT}/sweep-big)
expect(2 "--slurm 2 gives each task up to 50000 of the 100000 cases, more than 20000" sweep --samples 100000
       --slurm 2 --out ${OUT}/sweep-big)
expect(2 "--seed '-1': expected a whole number" sweep --samples 2 --seed -1 --dry-run --out ${OUT}/sweep-seed)
expect(2 "--modes: 'qp-fsm' is named twice" sweep --samples 2 --modes qp-fsm,qp-fsm --dry-run
       --out ${OUT}/sweep-modes)

# A world no robot lives in (docs/scenarios.md, "Plausible worlds"): each ran, as if the value were not there.
expect(2 "occluder.position = '1e308 0.19 0.06': every coordinate must lie within 2 m" ${SIM}
       "--set" "occluder.position=1e308 0.19 0.06")
expect(2 "operator.waypoints = '5 5 5': waypoint 1: every coordinate must lie within 2 m" ${SIM}
       "--set" "operator.waypoints=5 5 5")
expect(2 "waypoint 1 lies under the table \\(z = -0.05 m" ${SIM} "--set" "operator.waypoints=0.40 0.10 -0.05")
expect(2 "waypoint 1 is out of the tool arm's reach: 1.[0-9]+ m from its first joint" ${SIM}
       "--set" "operator.waypoints=1.5 0.5 0.5")
expect(2 "occluder.position = '0.44 0.19 -0.2': the object lies wholly under the table" ${SIM}
       "--set" "occluder.position=0.44 0.19 -0.2")
expect(2 "goal.velocity = '0 0 -1': the object moves down into the table" ${SIM} "--set" "goal.velocity=0 0 -1"
       --set goal.move_start=0 --set goal.move_stop=0.2)
expect(2 "controller.tool_reference_offset = '8000 6000': the reference must lie inside the field of view's limits"
       ${SIM} "--set" "controller.tool_reference_offset=8000 6000")
# A camera with a focal length of 1e308 px (every QP failed), or one written as text or as a fraction of a
# pixel, a width of -640 and of 640.5 px (read as 0 and 640 by ViSP's parser).
foreach(case "px>554.3<;px>1e308<;px = 1e\\+308: must be a focal length in pixels, in \\[1, 100000\\]"
             "px>554.3<;px>abc<;px = 'abc': expected a finite number"
             "px>554.3<;px>1e-300<;px = '1e-300': must be a focal length in pixels"
             "image_width>640<;image_width>-640<;image_width = '-640': expected a whole number of pixels"
             "image_width>640<;image_width>640.5<;image_width = '640.5': expected a whole number of pixels")
  list(GET case 0 from)
  list(GET case 1 to)
  list(GET case 2 message)
  string(REPLACE "${from}" "${to}" xml "${webcam}")
  string(MAKE_C_IDENTIFIER "${to}" name)
  file(WRITE ${OUT}/cam-${name}.xml "${xml}")
  expect(2 "cam-${name}.xml: camera 'webcam': ${message}" ${SIM} --set camera.calibration=${OUT}/cam-${name}.xml)
endforeach()
# A robot model with a 10 m link box and acceleration limits of 1e308 rad/s^2.
file(READ ${DATA}/robots/yumi.ini robot)
string(REPLACE "urdf = yumi.urdf" "urdf = ${DATA}/robots/yumi.urdf" robot "${robot}")
string(REGEX REPLACE "acceleration_limits = 5 5 5 5 8 8 8" "acceleration_limits = 5 5 5 5 8 8 1e308" fast "${robot}")
file(WRITE ${OUT}/fast.ini "${fast}")
expect(2 "fast.ini: .*acceleration_limits = '5 5 5 5 8 8 1e308': every limit must be in \\(0, 1000\\] rad/s\\^2"
       model --robot ${OUT}/fast.ini)
string(REGEX REPLACE "occluders = \"([a-z_]+) ([0-9]) ([-0-9.]+) ([-0-9.]+) ([-0-9.]+) [-0-9.]+"
                     "occluders = \"\\1 \\2 \\3 \\4 \\5 10" long "${robot}")
file(WRITE ${OUT}/long.ini "${long}")
expect(2 "long.ini: .*every half size must be in \\(0, 1\\] m" model --robot ${OUT}/long.ini)
# controller.defaults naming a directory, /dev/null or an empty file: the built-in defaults ran silently.
file(WRITE ${OUT}/empty.ini "")
expect(2 "controller.defaults = '${OUT}': ${OUT} is not a file" ${SIM} --set controller.defaults=${OUT})
expect(2 "controller.defaults = '/dev/null': /dev/null is not a file" ${SIM} --set controller.defaults=/dev/null)
expect(2 "controller.defaults = '${OUT}/empty.ini': ${OUT}/empty.ini sets no key" ${SIM}
       --set controller.defaults=${OUT}/empty.ini)
# A directory as the scenario (said "missing key 'duration'"); a value with a NUL byte (cut at it); a 50 MB
# value (echoed whole).
expect(2 "${OUT}: is a directory, not a settings file" sim --headless --quiet --scenario ${OUT})
file(READ ${DATA}/scenarios/reach-clear.ini clear)
string(REPLACE "../" "${DATA}/" clear "${clear}")
file(WRITE ${OUT}/nul.ini "${clear}\n")
execute_process(COMMAND sh -c "printf '[log]\\ndecimation = 1\\0002\\n' >> '${OUT}/nul.ini'")
expect(2 "nul.ini: log.decimation: the line holds a NUL byte" sim --headless --quiet --no-plots --scenario ${OUT}/nul.ini
       --out ${OUT}/nul-run)
string(REPEAT "x" 1000000 long_value)
file(WRITE ${OUT}/long-value.ini "${clear}\n[vision]\nsource = ${long_value}\n")
expect(2 "vision.source = 'x+\\.\\.\\. \\(1000000 characters\\)'" sim --headless --quiet --no-plots
       --scenario ${OUT}/long-value.ini --out ${OUT}/long-run)
# A malformed master recording is bad input (it exited 1, as a failed run); --record-camera without a
# camera image likewise.
file(WRITE ${OUT}/replay.csv "t,x,y,z\n0,0,0,0\nzero,1,2,3\n")
expect(2 "operator.replay = '${OUT}/replay.csv': .*replay.csv:3: expected t,x,y,z" ${SIM}
       --set operator.replay=${OUT}/replay.csv)
expect(2 "--record-camera '${OUT}/c.avi' needs vision.source = rendered" ${SIM} --record-camera ${OUT}/c.avi)
# track: the model-based tracker with a tag sheet (ignored), a directory as --input (a raw substr error), a
# pattern that matches no file, a truncated PNG (without the file's name), a 20000 x 20000 PNG (decoded
# whole before its size was refused: here only its header exists).
set(TRACK track --camera ${SHEET_CAMERA} --scene 36h11:0.053)
expect(2 "--model-tracking edges: the model-based tracker needs a scene file, not the tag sheet '36h11:0.053'"
       ${TRACK} --input ${IMG} --model-tracking edges)
expect(2 "--model-tracking 'foo': expected off, klt, edges or edges\\+klt" ${TRACK} --input ${IMG} --model-tracking foo)
expect(2 "${OUT}: is a directory; --input is an image" ${TRACK} --input ${OUT})
expect(2 "${OUT}/none%04d.png: no frame of this image sequence exists \\(looked for ${OUT}/none0000.png" ${TRACK}
       --input ${OUT}/none%04d.png)
execute_process(COMMAND sh -c "head -c 1000 '${IMAGES}/AprilTag/AprilTag.pgm' > '${OUT}/cut.pgm'")
expect(2 "${OUT}/cut.pgm: cannot read the image" ${TRACK} --input ${OUT}/cut.pgm)
# A video cut short: the frames its header announces and that are not there are missing (exit 1, as a
# missing frame of an image sequence; it exited 0 with a note).
execute_process(COMMAND ${CLEARVIEW} sim --headless --quiet --no-plots --out ${OUT}/avi-run --set duration=2
                        --set vision.source=rendered --record-camera ${OUT}/whole.avi RESULT_VARIABLE rc)
file(SIZE ${OUT}/whole.avi avi_bytes)
math(EXPR half "${avi_bytes} / 2")
execute_process(COMMAND head -c ${half} ${OUT}/whole.avi OUTPUT_FILE ${OUT}/cut.avi)
expect(1 "cut.avi ends after [0-9]+ frames \\(its header announces 40\\)" track --camera
       ${DATA}/cameras/webcam-640x480.xml --scene 36h11:0.053 --input ${OUT}/cut.avi --quiet)
# The PNG signature and an IHDR of 20000 x 20000 (0x4E20), nothing after it.
execute_process(COMMAND printf "\\211PNG\\r\\n\\032\\n\\000\\000\\000\\rIHDR\\000\\000N \\000\\000N \\010\\000\\000\\000\\000"
                OUTPUT_FILE ${OUT}/huge.png)
expect(2 "${OUT}/huge.png: an image of 20000 x 20000 px \\(each side must be 1..8192\\): not read" ${TRACK}
       --input ${OUT}/huge.png)
# A drawn value out of range is blamed on the --vary that drew it (it was "--set").
expect(2 "--vary 'vision.noise_px=-5:-4' drew, in case 0, vision.noise_px = '-4" sweep --samples 1 --dry-run
       --vary vision.noise_px=-5:-4 --out ${OUT}/sweep-vary)
# A stray word on the command line (it was dropped, and the command ran as if it were not there).
expect(2 "too many positional options" ${SIM} foo)
expect(2 "too many positional options" sweep --samples 1 --dry-run --out ${OUT}/sweep-stray bar)
# Progress into a file or a pipe: one line every tenth, no carriage returns (docs/sweep.md's promise; sim
# and track wrote their terminal redraws there).
execute_process(COMMAND ${CLEARVIEW} sim --headless --no-plots --out ${OUT}/progress --set duration=1
                RESULT_VARIABLE rc ERROR_VARIABLE err)
string(FIND "${err}" "\r" cr)
string(REGEX MATCHALL "sim reach-behind-occluder: +[0-9]+%" lines "${err}")
list(LENGTH lines line_count)
if(NOT rc EQUAL 0 OR NOT cr EQUAL -1 OR line_count LESS 10)
  message(FATAL_ERROR "sim's progress off a terminal: exit ${rc}, ${line_count} lines, carriage return at ${cr}:\n${err}")
endif()
# An executable copied away from its data, with no CLEARVIEW_DATA: the lookup's message and exit 2 (it was an
# uncaught exception, an abort).
file(MAKE_DIRECTORY ${OUT}/lone/bin)
file(COPY ${CLEARVIEW} DESTINATION ${OUT}/lone/bin)
get_filename_component(exe_name ${CLEARVIEW} NAME)
set(saved_data "$ENV{CLEARVIEW_DATA}")
set(ENV{CLEARVIEW_DATA} "")
set(CLEARVIEW_SAVED ${CLEARVIEW})
set(CLEARVIEW ${OUT}/lone/bin/${exe_name})
expect(2 "clearview sim: cannot find clearview's data \\(looked in .*lone/bin/data.*\\); set CLEARVIEW_DATA" ${SIM})
set(CLEARVIEW ${CLEARVIEW_SAVED})
set(ENV{CLEARVIEW_DATA} "${saved_data}")
