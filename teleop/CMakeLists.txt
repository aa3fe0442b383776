# clearview_teleop: master devices (scripted, CSV replay, keyboard, gamepad through SDL2, SpaceMouse through
# spacenavd) and the master -> TCP velocity mapping.
pkg_check_modules(SDL2 REQUIRED IMPORTED_TARGET GLOBAL sdl2)
add_library(clearview_teleop gamepad_master.cpp keyboard_master.cpp master_factory.cpp master_mapping.cpp scripted_master.cpp
                            spacemouse_master.cpp)
clearview_include_root(clearview_teleop teleop ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(clearview_teleop PUBLIC clearview_core Eigen3::Eigen PRIVATE PkgConfig::SDL2)
