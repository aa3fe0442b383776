# clearview_core: the plain types and helpers every module shares (camera intrinsics, the observation and
# the master command, size limits, number parsing, the data directory, layered INI settings and their
# schemas). It depends on nothing of ours.
add_library(clearview_core data_directory.cpp number_parsing.cpp settings.cpp settings_schema.cpp statistics.cpp)
clearview_include_root(clearview_core core ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(clearview_core PUBLIC Eigen3::Eigen PRIVATE Boost::program_options)
