#include "app/image_draw.h"

#include "core/camera_intrinsics.h"

#include <visp3/core/vpImageDraw.h>

#include <cmath>

namespace clearview::app {

bool clipSegment(Eigen::Vector2d& a, Eigen::Vector2d& b, const Eigen::Vector2d& lo,
                 const Eigen::Vector2d& hi) {
  if (!a.allFinite() || !b.allFinite()) return false;
  const Eigen::Vector2d d = b - a;
  double t0 = 0.0, t1 = 1.0;
  // Each side: p t <= q keeps the part of a + t d inside it.
  const double p[4] = {-d.x(), d.x(), -d.y(), d.y()};
  const double q[4] = {a.x() - lo.x(), hi.x() - a.x(), a.y() - lo.y(), hi.y() - a.y()};
  for (int k = 0; k < 4; ++k) {
    if (p[k] == 0.0) {
      if (q[k] < 0.0) return false;  // parallel to the side, outside it
      continue;
    }
    const double t = q[k] / p[k];
    if (p[k] < 0.0)
      t0 = std::max(t0, t);
    else
      t1 = std::min(t1, t);
    if (t0 > t1) return false;
  }
  const Eigen::Vector2d a0 = a;
  a = a0 + t0 * d;
  b = a0 + t1 * d;
  return true;
}

void drawLine(vpImage<vpRGBa>& I, const Eigen::Vector2d& a, const Eigen::Vector2d& b, const vpColor& colour,
              unsigned thickness) {
  if (I.getWidth() == 0 || I.getHeight() == 0) return;
  const double margin = thickness + 1.0;
  const Eigen::Vector2d lo(margin, margin), hi(I.getWidth() - 1.0 - margin, I.getHeight() - 1.0 - margin);
  if (!(hi.x() > lo.x() && hi.y() > lo.y())) return;
  Eigen::Vector2d p = a, q = b;
  if (!clipSegment(p, q, lo, hi)) return;
  vpImageDraw::drawLine(I, vpImagePoint(p.y(), p.x()), vpImagePoint(q.y(), q.x()), colour, thickness);
}

void drawPolygon(vpImage<vpRGBa>& I, const Eigen::Vector2d* points, int count, const vpColor& colour,
                 unsigned thickness) {
  for (int i = 0; i < count && count > 1; ++i)
    drawLine(I, points[i], points[(i + 1) % count], colour, thickness);
}

void drawCross(vpImage<vpRGBa>& I, const Eigen::Vector2d& c, double size, const vpColor& colour,
               unsigned thickness) {
  const double h = 0.5 * size;
  drawLine(I, c - Eigen::Vector2d(h, 0), c + Eigen::Vector2d(h, 0), colour, thickness);
  drawLine(I, c - Eigen::Vector2d(0, h), c + Eigen::Vector2d(0, h), colour, thickness);
}

void drawCircle(vpImage<vpRGBa>& I, const Eigen::Vector2d& c, double radius, const vpColor& colour,
                unsigned thickness) {
  constexpr int kChords = 32;
  const double step = 2.0 * 3.14159265358979323846 / kChords;
  for (int k = 0; k < kChords; ++k)
    drawLine(I, c + radius * Eigen::Vector2d(std::cos(k * step), std::sin(k * step)),
             c + radius * Eigen::Vector2d(std::cos((k + 1) * step), std::sin((k + 1) * step)), colour,
             thickness);
}

void drawFrame(vpImage<vpRGBa>& I, const Eigen::Isometry3d& cMo, const CameraIntrinsics& camera, double size,
               unsigned thickness) {
  const CameraIntrinsics::Projection o = camera.project(cMo.translation(), 0.0);
  if (!o.in_front) return;
  const vpColor colours[3] = {vpColor::red, vpColor::green, vpColor::blue};
  for (int k = 0; k < 3; ++k) {
    const CameraIntrinsics::Projection tip =
        camera.project(cMo * Eigen::Vector3d(size * Eigen::Vector3d::Unit(k)), 0.0);
    if (tip.in_front) drawLine(I, o.uv, tip.uv, colours[k], thickness);
  }
}

}  // namespace clearview::app
