#pragma once
/// \file image_draw.h
/// Drawing into images, every line clipped to the image before ViSP draws it. ViSP 3.5's
/// vpImageDraw::drawLine writes outside the image for some lines that pass just outside it: on a 640 x 480
/// image, the line (u, v) = (-2.15, 0.85) -> (19.67, -2.78) overwrites the heap ahead of the image (found by
/// a sweep run that aborted in free() when the camera view was destroyed). So no line reaches ViSP with an
/// end outside the image, a margin of its thickness inside.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <visp3/core/vpColor.h>
#include <visp3/core/vpImage.h>
#include <visp3/core/vpRGBa.h>

namespace clearview {
struct CameraIntrinsics;
}

namespace clearview::app {

/// Clips segment a-b to the rectangle [lo, hi] (Liang-Barsky); false when nothing of it is inside (or an
/// end is not finite). The clipped ends lie on the original segment.
bool clipSegment(Eigen::Vector2d& a, Eigen::Vector2d& b, const Eigen::Vector2d& lo,
                 const Eigen::Vector2d& hi);

/// Points are (u, v) pixels; what falls outside the image is left out.
void drawLine(vpImage<vpRGBa>& I, const Eigen::Vector2d& a, const Eigen::Vector2d& b, const vpColor& colour,
              unsigned thickness = 1);
void drawPolygon(vpImage<vpRGBa>& I, const Eigen::Vector2d* points, int count, const vpColor& colour,
                 unsigned thickness = 1);
void drawCross(vpImage<vpRGBa>& I, const Eigen::Vector2d& centre, double size, const vpColor& colour,
               unsigned thickness = 1);
/// A circle as 32 chords.
void drawCircle(vpImage<vpRGBa>& I, const Eigen::Vector2d& centre, double radius, const vpColor& colour,
                unsigned thickness = 1);
/// The axes of frame cMo (x red, y green, z blue), `size` m long, through the camera.
void drawFrame(vpImage<vpRGBa>& I, const Eigen::Isometry3d& cMo, const CameraIntrinsics& camera, double size,
               unsigned thickness = 1);

}  // namespace clearview::app
