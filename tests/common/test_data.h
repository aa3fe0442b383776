#pragma once
// The shipped data files for every test program (CLEARVIEW_TEST_DATA_DIR is set by tests/CMakeLists.txt).

#include <string>

namespace clearview::test {

/// The source tree's data/ folder.
inline std::string dataDir() {
  return CLEARVIEW_TEST_DATA_DIR;
}

/// A file of data/, e.g. dataFile("robots/yumi.ini").
inline std::string dataFile(const std::string& relative) {
  return dataDir() + "/" + relative;
}

inline std::string yumiModelFile() {
  return dataFile("robots/yumi.ini");
}

}  // namespace clearview::test
