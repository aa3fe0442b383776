#include "app/camera_calibration.h"

#include "core/number_parsing.h"
#include "core/quiet_stdout.h"
#include "core/settings.h"

#include <visp3/core/vpXmlParserCamera.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace clearview::app {
namespace {

namespace fs = std::filesystem;

/// ViSP's XML parser reads numbers with atof and atoi: "abc" and 1e-300 came out as px = 0, -640 as width
/// 0, 640.5 as 640. The text of every <px>, <py>, <u0>, <v0> (numbers) and <image_width>, <image_height>
/// (whole numbers) of the file is checked first, as written.
void checkCameraXmlText(const std::string& file, const std::string& name) {
  std::error_code ec;
  const auto bytes = fs::file_size(file, ec);
  constexpr std::uintmax_t kMaxBytes = 1 << 20;  // calibration files are a few kB
  if (ec || bytes > kMaxBytes)
    throw SettingsError(file + ": not a camera calibration file (" +
                        (ec ? ec.message() : std::to_string(bytes) + " bytes, at most 1 MiB") + ")");
  std::ifstream in(file);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const char* tag : {"px", "py", "u0", "v0", "image_width", "image_height"}) {
    const std::string open = std::string("<") + tag + ">", close = std::string("</") + tag + ">";
    const bool whole = tag[0] == 'i';
    for (size_t at = text.find(open); at != std::string::npos; at = text.find(open, at + 1)) {
      const size_t begin = at + open.size(), end = text.find(close, begin);
      if (end == std::string::npos) break;  // ViSP's parser reports the broken file
      std::string value = text.substr(begin, end - begin);
      value.erase(0, value.find_first_not_of(" \t\r\n"));
      value.erase(value.find_last_not_of(" \t\r\n") + 1);
      double number = 0;
      long count = 0;
      const bool ok = whole ? parseCount(value, count) && count > 0 : parseFiniteNumber(value, number);
      if (!ok)
        throw SettingsError(file + ": camera '" + name + "': " + tag + " = '" + shortened(value) +
                            "': expected " + (whole ? "a whole number of pixels" : "a finite number"));
      if ((tag == std::string("px") || tag == std::string("py")) && !(number >= 1.0))
        throw SettingsError(file + ": camera '" + name + "': " + tag + " = '" + value +
                            "': must be a focal length in pixels, in [1, 100000]");
    }
  }
}

}  // namespace

CameraIntrinsics loadCameraCalibration(const std::string& file, const std::string& name) {
  if (!fs::exists(file)) throw SettingsError(file + ": camera calibration file not found");
  checkCameraXmlText(file, name);
  vpXmlParserCamera parser;
  vpCameraParameters cam;
  int rc = vpXmlParserCamera::SEQUENCE_ERROR;
  {
    // The parser prints its own diagnostics on std::cout, and throws on some values (e.g. px = 0).
    QuietStdout quiet;
    try {
      rc = parser.parse(cam, file, name, vpCameraParameters::perspectiveProjWithoutDistortion);
    } catch (const std::exception& e) {
      throw SettingsError(file + ": camera '" + name + "' cannot be read: " + e.what());
    }
  }
  if (rc != vpXmlParserCamera::SEQUENCE_OK)
    throw SettingsError(file + ": no camera '" + name + "' with a perspectiveProjWithoutDistortion model");
  CameraIntrinsics c;
  c.px = cam.get_px();
  c.py = cam.get_py();
  c.u0 = cam.get_u0();
  c.v0 = cam.get_v0();
  const unsigned width = parser.getWidth(), height = parser.getHeight();
  checkCameraIntrinsics(file + ": camera '" + name + "'", c.px, c.py, c.u0, c.v0, width, height);
  c.width = static_cast<int>(width);
  c.height = static_cast<int>(height);
  return c;
}

void checkCameraIntrinsics(const std::string& where, double px, double py, double u0, double v0,
                           unsigned width, unsigned height) {
  auto bad = [&](const std::string& key, const std::string& value, const std::string& why) {
    throw SettingsError(where + ": " + key + " = " + value + ": " + why);
  };
  auto text = formatNumber;
  // 1e5 px is a 0.3 degree field of view across 640 px: no camera that sees a table (px = 1e308 was taken
  // and failed every QP).
  constexpr double kMaxFocal = 1e5;
  if (!(std::isfinite(px) && px >= 1 && px <= kMaxFocal))
    bad("px", text(px), "must be a focal length in pixels, in [1, 100000]");
  if (!(std::isfinite(py) && py >= 1 && py <= kMaxFocal))
    bad("py", text(py), "must be a focal length in pixels, in [1, 100000]");
  if (width < kMinImageSide || width > kMaxImageSide || height < kMinImageSide || height > kMaxImageSide)
    bad("image_width x image_height", std::to_string(width) + " x " + std::to_string(height),
        "each side must be " + std::to_string(kMinImageSide) + ".." + std::to_string(kMaxImageSide) + " px");
  if (!(std::isfinite(u0) && u0 >= 0 && u0 <= width))
    bad("u0", text(u0), "must lie in the image, 0.." + std::to_string(width));
  if (!(std::isfinite(v0) && v0 >= 0 && v0 <= height))
    bad("v0", text(v0), "must lie in the image, 0.." + std::to_string(height));
}

}  // namespace clearview::app
