#pragma once
/// \file data_directory.h
/// Where clearview's shipped data files (robot model, calibrations, scenes, scenarios) are.

#include <string>

namespace clearview {

/// The data directory: $CLEARVIEW_DATA if set, otherwise found next to the executable: `<bin>/data` (a build
/// tree links it to the source tree's data/), `<bin>/../data` (the test programs in build/tests) or
/// `<bin>/../share/clearview/data` (an install). Throws std::runtime_error naming the places looked in.
std::string dataDirectory();

}  // namespace clearview
