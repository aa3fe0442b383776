# clearview_tracking: scene objects (.cao models) and AprilTag detection with pose. Model-based refinement,
# the scene file, video sources in the loop and the synthetic camera come with the rest of the tracking issue.
add_library(clearview_tracking
  apriltag_detector.cpp
  cao_model.cpp
  model_tracker.cpp
)
target_include_directories(clearview_tracking PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(clearview_tracking PUBLIC clearview_robots clearview_servo Eigen3::Eigen
                                            PRIVATE visp_core visp_detection visp_mbt)
