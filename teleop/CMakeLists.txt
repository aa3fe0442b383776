# clearview_teleop: master devices (scripted, CSV replay, keyboard, gamepad through SDL2, SpaceMouse through
# spacenavd, Novint Falcon through libusb with its emulator) and the master -> TCP velocity mapping.
pkg_check_modules(SDL2 REQUIRED IMPORTED_TARGET GLOBAL sdl2)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
find_package(Threads REQUIRED)
add_library(clearview_teleop falcon_emulator.cpp falcon_kinematics.cpp falcon_master.cpp falcon_protocol.cpp
                            falcon_usb.cpp gamepad_master.cpp keyboard_master.cpp master_factory.cpp
                            master_mapping.cpp scripted_master.cpp spacemouse_master.cpp)
clearview_include_root(clearview_teleop teleop ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(clearview_teleop PUBLIC clearview_core Eigen3::Eigen Threads::Threads
                      PRIVATE PkgConfig::SDL2 PkgConfig::LIBUSB)
