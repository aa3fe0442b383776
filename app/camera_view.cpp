#include "app/camera_view.h"

#include "app/image_draw.h"
#include "app/output_files.h"

#include <visp3/core/vpFont.h>
#include <visp3/core/vpImageConvert.h>
#include <visp3/gui/vpDisplayX.h>
#include <visp3/io/vpImageIo.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>

namespace clearview::app {
namespace {

constexpr size_t kTrailLength = 2000;  ///< points kept per trail (8 s at 250 Hz)
const vpColor kBackground(40, 44, 52);

bool finite(const Eigen::Vector2d& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y());
}

}  // namespace

struct CameraView::Impl {
  CameraIntrinsics camera;
  double fov_margin = 0.0;
  vpImage<vpRGBa> image;
  vpImage<vpRGBa> background;  ///< empty: plain
  std::unique_ptr<vpDisplayX> display;
  std::deque<Eigen::Vector2d> tool_trail, goal_trail;
  std::vector<std::string> keys;
  std::vector<Eigen::Vector2d> clicks;
  /// Made on the first frame drawn: vpFont rasterises its glyphs when built (11 ms), which every run paid
  /// at its start, before its first tick, even headless (the last frame is drawn only at the end).
  std::unique_ptr<vpFont> font;
  vpFont& typeface() {
    if (!font) font = std::make_unique<vpFont>(16, vpFont::GENERIC_MONOSPACE);
    return *font;
  }
  std::string warning;
};

CameraView::CameraView(const CameraIntrinsics& camera, double fov_margin_px, bool live)
    : impl_(std::make_unique<Impl>()) {
  impl_->camera = camera;
  impl_->fov_margin = fov_margin_px;
  impl_->image.resize(camera.height, camera.width, vpRGBa(kBackground.R, kBackground.G, kBackground.B));
  if (opensWindow(live)) {
    impl_->display = std::make_unique<vpDisplayX>();
    impl_->display->init(impl_->image, 40, 40, "clearview: camera view (q quits)");
  }
}

CameraView::~CameraView() = default;

void CameraView::setWarning(const std::string& text) {
  impl_->warning = text;
}

bool CameraView::opensWindow(bool live) {
  return live && std::getenv("DISPLAY");
}

bool CameraView::isLive() const {
  return impl_->display != nullptr;
}

void CameraView::render(double t, const Eigen::Vector2d& tool_uv, const ControlOutput& out) {
  Impl& v = *impl_;
  const FeatureSnapshot& c = out.features;
  vpImage<vpRGBa>& I = v.image;
  if (v.background.getSize() == I.getSize())
    I = v.background;
  else
    I = vpRGBa(kBackground.R, kBackground.G, kBackground.B);
  const double m = v.fov_margin, w = v.camera.width, h = v.camera.height;
  const Eigen::Vector2d frame[4] = {{m, m}, {w - m, m}, {w - m, h - m}, {m, h - m}};
  drawPolygon(I, frame, 4, vpColor(90, 96, 110), 1);

  // Occluder polygon (measured), goal polygon (measured) and trails.
  // Every occluder's outline (objects grey, tool-arm links blue-grey); the one S_O regulates thicker, with
  // its centroid.
  for (int id = 0; id < kMaxOccluderIds; ++id) {
    const FeatureSnapshot::Outline& o = c.occluders[id];
    if (o.size < 3) continue;
    const vpColor colour = id < kMaxOccluders ? vpColor(170, 170, 170) : vpColor(120, 150, 190);
    drawPolygon(I, o.hull.data(), o.size, colour, id == c.occluder ? 2 : 1);
  }
  if (c.occluder_seen) drawCross(I, c.occluder_centroid, 10, vpColor(170, 170, 170), 1);
  if (c.goal_seen) drawPolygon(I, c.goal.data(), c.goal_count, vpColor(255, 140, 0), 2);
  auto drawTrail = [&](const std::deque<Eigen::Vector2d>& trail, const vpColor& colour) {
    for (size_t i = 1; i < trail.size(); ++i)
      drawLine(I, trail[i - 1], trail[i], colour, 1);
  };
  drawTrail(v.goal_trail, vpColor(255, 190, 110));
  drawTrail(v.tool_trail, vpColor(110, 170, 255));

  // References of the current state.
  if (out.state != FsmStateId::occlusion) {
    if (out.state != FsmStateId::conclusion && finite(c.tool_reference))
      drawCross(I, c.tool_reference, 14, vpColor(60, 120, 255), 1);
    if (finite(c.goal_reference)) drawCross(I, c.goal_reference, 14, vpColor(255, 120, 0), 1);
  } else if (finite(c.occluder_reference)) {
    drawCross(I, c.occluder_reference, 14, vpColor(200, 200, 200), 1);
  }
  if (finite(tool_uv)) drawCircle(I, tool_uv, 6, vpColor(60, 140, 255), 3);
  if (c.goal_seen) drawCircle(I, c.goal_centroid, 5, vpColor(255, 140, 0), 2);

  char text[160];
  static const char* names[] = {"S_S setup", "S_A approach", "S_C conclusion", "S_O occlusion"};
  std::snprintf(text, sizeof text, "t %5.2f s  %s", t, names[static_cast<int>(out.state)]);
  v.typeface().drawText(I, text, vpImagePoint(8, 8), vpColor::white);
  if (out.holding)
    v.typeface().drawText(I, "object lost: camera held", vpImagePoint(30, 8), vpColor(255, 90, 90));
  // 3D safety (docs/collision.md): the operator is told when the tool is held off a surface.
  if (out.no_way_round)
    v.typeface().drawText(I, "tool held at an object: no way round", vpImagePoint(52, 8),
                          vpColor(255, 90, 90));
  else if (out.sliding)
    v.typeface().drawText(I, "tool held off an object: sliding around it", vpImagePoint(52, 8),
                          vpColor(255, 200, 60));
  if (!v.warning.empty()) v.typeface().drawText(I, v.warning, vpImagePoint(74, 8), vpColor(255, 60, 60));
  if (std::isfinite(out.occlusion_margin))
    std::snprintf(text, sizeof text, "occlusion margin %.0f px%s", out.occlusion_margin,
                  out.occlusion_active ? "  (constraint active)" : "");
  else
    std::snprintf(text, sizeof text, "occlusion margin -");
  v.typeface().drawText(I, text, vpImagePoint(h - 24, 8),
                        out.occlusion_active ? vpColor(255, 90, 90) : vpColor::white);
}

void CameraView::track(const FeatureSnapshot& c, const Eigen::Vector2d& tool_uv) {
  Impl& v = *impl_;
  if (c.goal_seen) v.goal_trail.push_back(c.goal_centroid);
  if (finite(tool_uv)) v.tool_trail.push_back(tool_uv);
  for (auto* trail : {&v.tool_trail, &v.goal_trail})
    while (trail->size() > kTrailLength)
      trail->pop_front();
}

bool CameraView::show() {
  Impl& v = *impl_;
  if (!v.display) return true;
  vpDisplay::display(v.image);
  vpDisplay::flush(v.image);
  std::string key;
  while (vpDisplay::getKeyboardEvent(v.image, key, false)) {
    if (key == "q" || key == "Q" || key == "\x1b") return false;
    v.keys.push_back(key);
  }
  vpImagePoint where;
  vpMouseButton::vpMouseButtonType button;
  while (vpDisplay::getClick(v.image, where, button, false))
    if (button == vpMouseButton::button1) v.clicks.emplace_back(where.get_u(), where.get_v());
  return true;
}

std::vector<Eigen::Vector2d> CameraView::takeClicks() {
  std::vector<Eigen::Vector2d> out;
  out.swap(impl_->clicks);
  return out;
}

std::vector<std::string> CameraView::takeKeys() {
  std::vector<std::string> out;
  out.swap(impl_->keys);
  return out;
}

double CameraView::screenshot(const std::string& file) const {
  if (!impl_->display) return -1;
  vpImage<vpRGBa> capture;
  vpDisplay::getImage(impl_->image, capture);
  vpImageIo::write(capture, file);
  checkWritten(file);
  double sum = 0, sq = 0;
  for (unsigned i = 0; i < capture.getSize(); ++i) {
    const vpRGBa& p = capture.bitmap[i];
    const double g = (p.R + p.G + p.B) / 3.0;
    sum += g;
    sq += g * g;
  }
  const double n = std::max(1u, capture.getSize());
  return std::sqrt(std::max(0.0, sq / n - (sum / n) * (sum / n)));
}

void CameraView::save(const std::string& file) const {
  vpImageIo::write(impl_->image, file);
  checkWritten(file);
}

void CameraView::setBackground(const vpImage<unsigned char>& image) {
  vpImageConvert::convert(image, impl_->background);
}

const vpImage<vpRGBa>& CameraView::image() const {
  return impl_->image;
}

}  // namespace clearview::app
