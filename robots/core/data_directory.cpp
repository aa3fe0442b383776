#include "core/data_directory.h"

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <system_error>
#include <vector>

namespace clearview {

namespace fs = std::filesystem;

std::string dataDirectory() {
  if (const char* env = std::getenv("CLEARVIEW_DATA"); env && *env) return env;
  // Relative to the executable, so that a build or an install copied elsewhere still finds its data: no
  // path of the source tree is compiled in.
  static const std::string found = [] {
    std::error_code error;
    const fs::path exe = fs::read_symlink("/proc/self/exe", error);
    if (error)
      throw std::runtime_error("cannot find clearview's data: /proc/self/exe: " + error.message() +
                               "; set CLEARVIEW_DATA to the data directory");
    const fs::path dir = exe.parent_path();
    const std::vector<fs::path> places = {dir / "data", dir.parent_path() / "data",
                                          dir.parent_path() / "share" / "clearview" / "data"};
    for (const fs::path& p : places)
      if (fs::is_directory(p / "scenarios", error)) return p.lexically_normal().string();
    std::string looked;
    for (const fs::path& p : places)
      looked += (looked.empty() ? "" : ", ") + p.string();
    throw std::runtime_error("cannot find clearview's data (looked in " + looked +
                             "); set CLEARVIEW_DATA to the data directory");
  }();
  return found;
}

}  // namespace clearview
