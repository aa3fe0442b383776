# clearview_servo: features, tasks, constraints, QP assembly and solvers, the FSM, the controller.
add_library(clearview_servo
  active_set_solver.cpp
  ipopt_solver.cpp
  qp_problem.cpp
  qp_solver.cpp
  vpquadprog_solver.cpp
)
target_include_directories(clearview_servo PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(clearview_servo
  PUBLIC clearview_robots Eigen3::Eigen
  PRIVATE PkgConfig::IPOPT visp_core)
