#pragma once
/// \file camera_calibration.h
/// A camera's intrinsics from ViSP's XML calibration file, checked before they are used.

#include "core/camera_intrinsics.h"

#include <string>

namespace clearview::app {

/// Reads a ViSP XML camera calibration (vpXmlParserCamera), perspective model without distortion.
CameraIntrinsics loadCameraCalibration(const std::string& file, const std::string& camera_name);

/// Image sides the application accepts (px): the tag detector needs a few tags' worth of pixels, and the
/// renderer and the tracker allocate per pixel (8192 x 8192 is 64 MB per grey image).
inline constexpr unsigned kMinImageSide = 64, kMaxImageSide = 8192;

/// Throws SettingsError naming `where`, the key and its value unless px, py are finite and positive, the
/// image sides within kMinImageSide..kMaxImageSide and the principal point inside the image.
void checkCameraIntrinsics(const std::string& where, double px, double py, double u0, double v0,
                           unsigned width, unsigned height);

}  // namespace clearview::app
