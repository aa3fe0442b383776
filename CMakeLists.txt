cmake_minimum_required(VERSION 3.25)
project(clearview VERSION 0.1.0 LANGUAGES CXX)

# Occlusion-free visual servoing for shared-autonomy dual-arm teleoperation (Nicolis et al., RA-L 2018).

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Our own code builds with -Wall -Wextra and no warnings; third-party headers come in as system includes.
add_compile_options(-Wall -Wextra)

# Sanitizers over everything we build (docs/sanitizers.md): CLEARVIEW_SANITIZE=ON (or address) for
# AddressSanitizer, LeakSanitizer and UndefinedBehaviorSanitizer, =thread for ThreadSanitizer. Any finding
# aborts the program, so that a test run fails on it; tests/CMakeLists.txt gives the tests the options
# (a distinct exit code, the suppressions of third-party findings in tests/sanitizers/).
set(CLEARVIEW_SANITIZE OFF CACHE STRING "sanitizers: OFF, ON or address (address + undefined), thread")
set_property(CACHE CLEARVIEW_SANITIZE PROPERTY STRINGS OFF ON address thread)
if(CLEARVIEW_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(CLEARVIEW_SANITIZE STREQUAL "address" OR CLEARVIEW_SANITIZE)
  set(CLEARVIEW_SANITIZE address)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(CLEARVIEW_SANITIZE)
  # Every program gets the run-time options (an object library's objects are linked in whole: nothing
  # refers to the options' functions, a static library would drop them).
  add_library(clearview_sanitizer_options OBJECT tests/sanitizers/default_options.cpp)
  link_libraries(clearview_sanitizer_options)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
find_package(Boost 1.74 REQUIRED COMPONENTS program_options)
find_package(VISP 3.5 REQUIRED COMPONENTS visp_core visp_visual_features visp_gui visp_io visp_mbt visp_robot visp_vision)
find_package(nlohmann_json 3 REQUIRED)

# The shipped data files (robot model, calibrations, scenarios). The binary finds them next to itself
# (robots/robot_description.h, dataDirectory()): build/data links to the source tree's, an install copies
# them to <prefix>/share/clearview/data; the CLEARVIEW_DATA environment variable overrides both.
set(CLEARVIEW_DATA_DIR "${PROJECT_SOURCE_DIR}/data")
file(CREATE_LINK ${CLEARVIEW_DATA_DIR} ${PROJECT_BINARY_DIR}/data SYMBOLIC)
include(GNUInstallDirs)
install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/clearview/data)

# The arrows between modules (docs/architecture.md) are enforced by include roots: a library's public include
# directory is build/include/<library>/, holding one link named after its folder (build/include/clearview_servo/
# servo -> servo/). A module sees its own headers and those of the libraries it links, as "<module>/x.h"; an
# #include of any other module fails to compile. The test architecture.include_arrows checks the same
# arrows in the sources, tests included.
function(clearview_include_root target name dir)
  set(root ${PROJECT_BINARY_DIR}/include/${target})
  file(MAKE_DIRECTORY ${root})
  file(CREATE_LINK ${dir} ${root}/${name} SYMBOLIC)
  target_include_directories(${target} PUBLIC ${root})
endfunction()

add_subdirectory(robots/core)
add_subdirectory(robots)
add_subdirectory(servo)
add_subdirectory(teleop)
add_subdirectory(tracking)
add_subdirectory(app)

include(CTest)
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
