# clearview_core: the plain types and helpers every module shares (camera intrinsics, the observation and
# the master command, size limits, number parsing, the data directory). It depends on nothing of ours.
add_library(clearview_core data_directory.cpp number_parsing.cpp)
clearview_include_root(clearview_core core ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(clearview_core PUBLIC Eigen3::Eigen)
