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

  /// A camera-frame point in the image (the one projection of the code base).
  struct Projection {
    Eigen::Vector2d uv = Eigen::Vector2d::Zero();  ///< px; meaningless unless in_front
    double depth = 0.0;                            ///< m, the point's z in the camera frame
    bool in_front = false;                         ///< depth above the minimum asked for
  };
  /// The nearest depth (m) at which a point counts as in front of the camera by default.
  static constexpr double kMinDepth = 1e-3;

  Projection project(const Eigen::Vector3d& c, double min_depth = kMinDepth) const {
    Projection p;
    p.depth = c.z();
    if (!(c.z() > min_depth)) return p;
    p.uv = toPixel({c.x() / c.z(), c.y() / c.z()});
    p.in_front = true;
    return p;
  }
  /// Whether a pixel lies inside the image.
  bool contains(const Eigen::Vector2d& uv) const {
    return uv.x() >= 0 && uv.y() >= 0 && uv.x() < width && uv.y() < height;
  }

  Eigen::Vector2d toPixel(const Eigen::Vector2d& xy) const { return {u0 + px * xy.x(), v0 + py * xy.y()}; }
  Eigen::Vector2d toNormalized(const Eigen::Vector2d& uv) const {
    return {(uv.x() - u0) / px, (uv.y() - v0) / py};
  }
};

}  // namespace clearview
