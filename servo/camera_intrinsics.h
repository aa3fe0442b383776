#pragma once
/// \file camera_intrinsics.h
/// Pinhole intrinsics without distortion, in ViSP's convention (vpCameraParameters): u = u0 + px x,
/// v = v0 + py y, with (x, y) = (X/Z, Y/Z) the normalized coordinates of a point in the camera frame.

#include <Eigen/Core>

namespace clearview {

struct CameraIntrinsics {
  double px = 600.0, py = 600.0;  ///< focal lengths in pixels (lambda / d_x, lambda / d_y in the paper)
  double u0 = 320.0, v0 = 240.0;  ///< principal point, px
  int width = 640, height = 480;  ///< image size, px

  Eigen::Vector2d toPixel(const Eigen::Vector2d& xy) const { return {u0 + px * xy.x(), v0 + py * xy.y()}; }
  Eigen::Vector2d toNormalized(const Eigen::Vector2d& uv) const {
    return {(uv.x() - u0) / px, (uv.y() - v0) / py};
  }
};

}  // namespace clearview
