# clearview_tracking: the scene (AprilTag-marked .cao objects), tag detection and pose, model-based
# refinement, the object tracker that produces the controller's Observation, and the synthetic camera.
pkg_check_modules(APRILTAG REQUIRED IMPORTED_TARGET GLOBAL apriltag)  # GLOBAL: bench track calls it too
find_package(Threads REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc videoio calib3d features2d)
add_library(clearview_tracking
  apriltag_detector.cpp
  apriltag_family.cpp
  camera_calibration.cpp
  camera_capture.cpp
  cao_model.cpp
  hand_eye.cpp
  model_tracker.cpp
  object_tracker.cpp
  pose_refinement.cpp
  scene.cpp
  scene_renderer.cpp
  vision_thread.cpp
)
clearview_include_root(clearview_tracking tracking ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(clearview_tracking PUBLIC clearview_core Eigen3::Eigen Threads::Threads
                                            PRIVATE visp_core visp_mbt visp_robot visp_vision nlohmann_json::nlohmann_json PkgConfig::APRILTAG
                                                    opencv_core opencv_imgproc opencv_videoio opencv_calib3d
                                                    opencv_features2d)
