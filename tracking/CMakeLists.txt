# clearview_tracking: scene description (objects, .cao models). Detection, pose and model-based tracking,
# video sources and the synthetic camera come with the tracking issue.
add_library(clearview_tracking
  cao_model.cpp
)
target_include_directories(clearview_tracking PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(clearview_tracking PUBLIC Eigen3::Eigen)
