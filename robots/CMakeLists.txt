# clearview_robots: kinematic model from a data file, the Robot interface, the simulated dual arm, the ABB
# EGM driver (protobuf over UDP; the schema robots/egm.proto is written from ABB's field table).
find_package(Protobuf REQUIRED)
protobuf_generate_cpp(EGM_PROTO_SRCS EGM_PROTO_HDRS egm.proto)
add_library(clearview_egm_proto STATIC ${EGM_PROTO_SRCS})
target_include_directories(clearview_egm_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/..)
target_link_libraries(clearview_egm_proto PUBLIC protobuf::libprotobuf)
# Generated code: not ours to hold to -Wextra.
target_compile_options(clearview_egm_proto PRIVATE -w)
add_library(clearview_robots
  abb_axis_order.cpp
  arm_kinematics.cpp
  dual_arm_model.cpp
  egm_codec.cpp
  egm_robot.cpp
  fake_egm_controller.cpp
  joint_layout.cpp
  robot.cpp
  robot_description.cpp
  robot_factory.cpp
  simulated_dual_arm.cpp
)
clearview_include_root(clearview_robots robots ${CMAKE_CURRENT_SOURCE_DIR})
find_package(Threads REQUIRED)
target_link_libraries(clearview_robots PUBLIC clearview_core Eigen3::Eigen Threads::Threads PRIVATE PkgConfig::URDFDOM Boost::program_options
                                                                  clearview_egm_proto)
