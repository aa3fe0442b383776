#clearview_teleop : master devices and the master->TCP velocity mapping.
add_library(clearview_teleop keyboard_master.cpp master_mapping.cpp scripted_master.cpp)
    target_include_directories(clearview_teleop PUBLIC ${PROJECT_SOURCE_DIR})
        target_link_libraries(clearview_teleop PUBLIC Eigen3::Eigen)
