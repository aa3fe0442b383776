# clearview_servo: features, tasks, constraints, QP assembly and solvers, the FSM, the controller.
add_library(clearview_servo
  active_set_solver.cpp
  camera_motion_features.cpp
  collision_constraint.cpp
  collision_geometry.cpp
  controller.cpp
  controller_config.cpp
  controller_keys.cpp
  convex_hull.cpp
  fov_constraint.cpp
  fsm.cpp
  ibvs_controller.cpp
  image_point.cpp
  ipopt_solver.cpp
  joint_limit_constraint.cpp
  latency_predictor.cpp
  link_occluders.cpp
  master_tracking_task.cpp
  occlusion_constraint.cpp
  occlusion_geometry.cpp
  polygon_moments.cpp
  qp_assembly.cpp
  qp_problem.cpp
  qp_solver.cpp
  safe_qp_solve.cpp
  servo_context.cpp
  servo_controller.cpp
  servo_lag.cpp
  servo_reference.cpp
  slide_around.cpp
  vpquadprog_solver.cpp
)
clearview_include_root(clearview_servo servo ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(clearview_servo
  PUBLIC clearview_core clearview_robots Eigen3::Eigen
  PRIVATE PkgConfig::IPOPT visp_core)
