# clearview_robots: kinematic model from a data file, the Robot interface, the simulated dual arm.
add_library(clearview_robots
  abb_axis_order.cpp
  arm_kinematics.cpp
  dual_arm_model.cpp
    joint_layout.cpp
  number_parsing.cpp
  robot.cpp
  robot_description.cpp
  simulated_dual_arm.cpp
)
target_include_directories(clearview_robots PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(clearview_robots PUBLIC Eigen3::Eigen PRIVATE PkgConfig::URDFDOM Boost::program_options)
target_compile_definitions(clearview_robots PRIVATE CLEARVIEW_DATA_DIR="${CLEARVIEW_DATA_DIR}")
