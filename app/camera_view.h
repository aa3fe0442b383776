#pragma once
/// \file camera_view.h
/// What the operator sees: the camera image with the controller's features drawn over it (tool point and
/// trail, goal polygon and centroid trail, occluder polygon, image references, FoV margin, FSM state). Drawn
/// with vpImageDraw into an image, so that it exists without a display (camera_view.png of every run); shown
/// live in an X11 window (vpDisplayX) when asked and a display is available. Behind the overlay: the camera
/// image when there is one (the synthetic camera, a live camera), else a plain background.

#include "core/camera_intrinsics.h"
#include "servo/servo_controller.h"

#include <memory>
#include <string>
#include <vector>

class vpRGBa;
template <class Type>
class vpImage;

namespace clearview::app {

class CameraView {
 public:
  /// `fov_margin_px`: the controller's FoV margin (drawn as a frame); `live`: open an X11 window (only if
  /// $DISPLAY is set; check isLive()).
  CameraView(const CameraIntrinsics& camera, double fov_margin_px, bool live);
  ~CameraView();

  bool isLive() const;
  /// Would a view built with `live` open a window (is $DISPLAY set)?
  static bool opensWindow(bool live);
  /// Extends the trails (call every tick; cheap).
  void track(const FeatureSnapshot& features, const Eigen::Vector2d& tool_uv);
  /// Redraws the view from the tick's output (its features and state) and the true tool point.
  void render(double t, const Eigen::Vector2d& tool_uv, const ControlOutput& out);
  /// Shows the last render in the window (no-op without one). Returns false when the user asked to quit (q
  /// or Escape); other keys pressed meanwhile are kept for takeKeys().
  bool show();
  /// The keys pressed in the window since the last call (as vpDisplay names them).
  std::vector<std::string> takeKeys();
  /// The left clicks in the window since the last call (px).
  std::vector<Eigen::Vector2d> takeClicks();
  /// Grabs the window as the X server shows it (overlays included) into a PNG; returns the grey-level
  /// standard deviation of the capture (0 for a blank window), or -1 without a window.
  double screenshot(const std::string& file) const;
  /// Writes the last render as an image file (PNG).
  void save(const std::string& file) const;
  /// The camera image to draw over from the next render() on (grey, the calibration's size).
  void setBackground(const vpImage<unsigned char>& image);
  /// A warning drawn in red on every frame from the next render() on (empty: none), e.g. a safety layer off.
  void setWarning(const std::string& text);
  /// The last render (e.g. for a video recording).
  const vpImage<vpRGBa>& image() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace clearview::app
