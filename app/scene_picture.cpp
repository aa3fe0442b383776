#include "app/scene_picture.h"

#include "app/scenario.h"
#include "robots/dual_arm_model.h"
#include "servo/collision_constraint.h"
#include "servo/collision_geometry.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace clearview::app {

double capsuleClearance(const PlacedCapsule& c, const std::vector<std::vector<Eigen::Vector3d>>& boxes,
                        double table_height) {
  // The body stands on the table (its torso reaches below the plane): only the arms can touch it.
  double d = std::isfinite(table_height) && !c.onBody() ? std::min(c.a.z(), c.b.z()) - c.radius - table_height
                                                        : INFINITY;
  const Eigen::Vector3d axis[2] = {c.a, c.b};
  for (const std::vector<Eigen::Vector3d>& v : boxes)
    d = std::min(d, convexDistance(axis, 2, v.data(), static_cast<int>(v.size())).distance - c.radius);
  return d;
}

Eigen::Vector2d ScenePictureView::pixel(const Eigen::Vector3d& b, int panel) const {
  const CameraIntrinsics::Projection p = camera.project(cMb * b, 0.05);
  if (!p.in_front) return Eigen::Vector2d::Constant(NAN);
  return p.uv + Eigen::Vector2d(panel * kScenePanelWidth, kSceneCaptionHeight);
}

ScenePictureView scenePictureView() {
  ScenePictureView v;
  v.camera.width = kScenePanelWidth;
  v.camera.height = kScenePanelHeight;
  v.camera.px = v.camera.py = 820.0;
  v.camera.u0 = kScenePanelWidth / 2.0;
  v.camera.v0 = kScenePanelHeight / 2.0;
  // Look-at: from the robot's right front, above the table, at the middle of the workspace.
  const Eigen::Vector3d eye(1.2, -0.8, 0.72), target(0.34, 0.03, 0.17);
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();  // right in the image
  const Eigen::Vector3d y = z.cross(x);                                      // down in the image
  Eigen::Matrix3d bRc;
  bRc.col(0) = x;
  bRc.col(1) = y;
  bRc.col(2) = z;
  Eigen::Isometry3d bMc = Eigen::Isometry3d::Identity();
  bMc.linear() = bRc;
  bMc.translation() = eye;
  v.cMb = bMc.inverse();
  return v;
}

namespace {

constexpr int kShift = 4;  ///< OpenCV's fixed-point bits: sub-pixel polygons
constexpr double kScale = 1 << kShift;
/// An occlusion margin under this (px) makes the middle panel the deepest occlusion risk.
constexpr double kRiskMargin = 30.0;

cv::Point fixedPoint(const Eigen::Vector2d& p) {
  return {static_cast<int>(std::lround(p.x() * kScale)), static_cast<int>(std::lround(p.y() * kScale))};
}
cv::Scalar bgr(double r, double g, double b) {
  return {b, g, r};
}
cv::Scalar shaded(const cv::Scalar& c, double f) {
  return {c[0] * f, c[1] * f, c[2] * f};
}

/// An axis-aligned box of `size` centred at the origin, as a convex model (a measured object's bounding box).
CaoModel boxModel(const Eigen::Vector3d& size) {
  CaoModel m;
  for (int i = 0; i < 8; ++i)
    m.points.push_back(0.5 *
                       size.cwiseProduct(Eigen::Vector3d(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1)));
  // Each face by the axis it faces along and its sign, its corners in order around it.
  m.faces = {{0, 2, 6, 4}, {1, 5, 7, 3}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 6, 7, 5}};
  m.normals = {-Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitX(),  -Eigen::Vector3d::UnitY(),
               Eigen::Vector3d::UnitY(),  -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ()};
  return m;
}

/// A filled shape at a depth, drawn far to near.
struct Shape {
  double depth = 0;
  std::vector<cv::Point> polygon;  ///< fixed-point pixels
  std::vector<std::pair<cv::Point, int>> discs;
  cv::Scalar fill, edge;
};

const cv::Scalar kBackground = bgr(246, 246, 248), kTableColour = bgr(214, 212, 204),
                 kGrid = bgr(190, 188, 180), kBoxColour = bgr(176, 122, 72),
                 kMeasuredColour = bgr(80, 130, 230), kGoalColour = bgr(70, 170, 90),
                 kCameraArm = bgr(96, 130, 176), kToolArm = bgr(150, 150, 158),
                 kBodyColour = bgr(120, 120, 126), kContact = bgr(220, 30, 30), kHeldOff = bgr(250, 140, 30),
                 kPath = bgr(40, 40, 40), kFrustum = bgr(20, 170, 200), kText = bgr(20, 20, 20);

}  // namespace

struct ScenePicture::Impl {
  Impl(const Scenario& s, bool truth, const CameraIntrinsics& cam)
      : sc(s), world_truth(truth), camera(cam), view(scenePictureView()), model(loadRobotModel(s)) {
    goal_model = sc.goal.scaledModel();
    for (const SimBox& b : sc.occluders)
      box_models.push_back(b.scaledModel());
  }

  void panel(cv::Mat& image, int index, const OutputTick& k, const std::string& caption) const;
  class Painter;

  const Scenario& sc;
  bool world_truth;
  CameraIntrinsics camera;
  ScenePictureView view;
  mutable DualArmModel model;
  CaoModel goal_model;
  std::vector<CaoModel> box_models;
  std::vector<Eigen::Vector3d> path;  ///< the TCP, every kPathStride ticks
  static constexpr long kPathStride = 4;
  bool have_first = false;
  OutputTick first, last, risk, closest;
  double min_margin = INFINITY, min_arm = INFINITY;
};

ScenePicture::ScenePicture(const Scenario& scenario, bool world_truth, const CameraIntrinsics& camera)
    : impl_(std::make_unique<Impl>(scenario, world_truth, camera)) {}

ScenePicture::~ScenePicture() = default;

void ScenePicture::add(const OutputTick& k) {
  Impl& m = *impl_;
  if (!m.have_first) {
    m.first = m.risk = m.closest = k;
    m.have_first = true;
  }
  m.last = k;
  if (k.k % Impl::kPathStride == 0) m.path.push_back(k.tcp_b);
  if (k.true_margin < m.min_margin) {
    m.min_margin = k.true_margin;
    m.risk = k;
  }
  if (k.out.min_arm_distance < m.min_arm) {
    m.min_arm = k.out.min_arm_distance;
    m.closest = k;
  }
}

/// One panel of the picture: the view's projection into it (pixels below the caption, fixed point for
/// OpenCV), and the table, the objects and the robot's capsules as shapes painted far to near.
class ScenePicture::Impl::Painter {
 public:
  Painter(const Impl& impl, cv::Mat panel) : m(impl), p(panel), eye(impl.view.cMb.inverse().translation()) {}

  Eigen::Vector2d px(const Eigen::Vector3d& b, double* depth = nullptr) const {
    const Eigen::Vector3d c = m.view.cMb * b;
    if (depth) *depth = c.z();
    const CameraIntrinsics::Projection pr = m.view.camera.project(c, 0.05);
    return pr.in_front ? Eigen::Vector2d(pr.uv + Eigen::Vector2d(0, kSceneCaptionHeight))
                       : Eigen::Vector2d::Constant(NAN);
  }
  /// The table at height h, its 10 cm grid (drawn at once: everything stands on it).
  void table(double h);
  /// A convex solid's faces turned to the view, shaded by the light.
  void solid(const CaoModel& model, const Eigen::Vector3d& centre, const cv::Scalar& colour);
  /// The goal, the boxes (the world's, or as measured on a real robot: their bounding boxes).
  void objects(const OutputTick& k, const Eigen::Isometry3d& bMc,
               std::vector<std::vector<Eigen::Vector3d>>& boxes);
  /// The robot's capsules: a band between the two end discs, coloured by their clearance.
  void capsules(const std::vector<std::vector<Eigen::Vector3d>>& boxes, const CollisionConfig& cc);
  /// The shapes, far to near.
  void paint();
  /// On top: the tool's whole path (up to this moment darker), the camera's frustum, the TCP.
  void overlays(const OutputTick& k, const Eigen::Isometry3d& bMc);

 private:
  const Impl& m;
  cv::Mat p;
  const Eigen::Vector3d light = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
  const Eigen::Vector3d eye;
  std::vector<Shape> shapes;
};

void ScenePicture::Impl::Painter::table(double h) {
  Shape t;
  t.depth = INFINITY;
  for (const Eigen::Vector3d& c : {Eigen::Vector3d(-0.1, -0.55, h), Eigen::Vector3d(0.8, -0.55, h),
                                   Eigen::Vector3d(0.8, 0.55, h), Eigen::Vector3d(-0.1, 0.55, h)})
    t.polygon.push_back(fixedPoint(px(c)));
  t.fill = kTableColour;
  t.edge = kGrid;
  cv::fillConvexPoly(p, t.polygon, t.fill, cv::LINE_AA, kShift);
  for (double s = -0.1; s <= 0.8 + 1e-9; s += 0.1)
    cv::line(p, fixedPoint(px({s, -0.55, h})), fixedPoint(px({s, 0.55, h})), kGrid, 1, cv::LINE_AA, kShift);
  for (double s = -0.5; s <= 0.5 + 1e-9; s += 0.1)
    cv::line(p, fixedPoint(px({-0.1, s, h})), fixedPoint(px({0.8, s, h})), kGrid, 1, cv::LINE_AA, kShift);
}

void ScenePicture::Impl::Painter::solid(const CaoModel& model, const Eigen::Vector3d& centre,
                                        const cv::Scalar& colour) {
  for (size_t f = 0; f < model.faces.size(); ++f) {
    const Eigen::Vector3d n = model.normals[f];
    Eigen::Vector3d mid = Eigen::Vector3d::Zero();
    for (int i : model.faces[f])
      mid += centre + model.points[static_cast<size_t>(i)];
    mid /= static_cast<double>(model.faces[f].size());
    if (n.dot(eye - mid) <= 0) continue;
    Shape s;
    double depth = 0;
    px(mid, &depth);
    s.depth = depth;
    for (int i : model.faces[f])
      s.polygon.push_back(fixedPoint(px(centre + model.points[static_cast<size_t>(i)])));
    s.fill = shaded(colour, 0.6 + 0.4 * std::max(0.0, n.dot(light)));
    s.edge = shaded(colour, 0.45);
    shapes.push_back(std::move(s));
  }
}

void ScenePicture::Impl::Painter::objects(const OutputTick& k, const Eigen::Isometry3d& bMc,
                                          std::vector<std::vector<Eigen::Vector3d>>& boxes) {
  solid(m.goal_model, m.sc.goal.centreAt(k.t), kGoalColour);
  if (m.world_truth) {
    for (size_t i = 0; i < m.sc.occluders.size(); ++i) {
      solid(m.box_models[i], m.sc.occluders[i].centreAt(k.t), kBoxColour);
      boxes.push_back(m.sc.occluders[i].verticesAt(k.t));
    }
  }
  if (!m.world_truth)  // a real robot: the boxes as measured, their bounding boxes
    for (int i = 0; i < k.measured_count; ++i) {
      const ObservedSolid& o = k.measured[static_cast<size_t>(i)];
      if (o.count == 0) continue;
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
      for (int j = 0; j < o.count; ++j) {
        const Eigen::Vector3d b = bMc * o.points_c[static_cast<size_t>(j)];
        lo = lo.cwiseMin(b);
        hi = hi.cwiseMax(b);
      }
      solid(boxModel((hi - lo).cwiseMax(1e-3)), 0.5 * (lo + hi), kMeasuredColour);
    }
}

void ScenePicture::Impl::Painter::capsules(const std::vector<std::vector<Eigen::Vector3d>>& boxes,
                                           const CollisionConfig& cc) {
  // The robot's capsules: a band between the two end discs.
  std::vector<PlacedCapsule> capsules;
  placeRobotCapsules(m.model, capsules);
  for (const PlacedCapsule& c : capsules) {
    double za = 0, zb = 0;
    const Eigen::Vector2d a = px(c.a, &za), b = px(c.b, &zb);
    if (!a.allFinite() || !b.allFinite()) continue;
    const double ra = m.view.camera.px * c.radius / za, rb = m.view.camera.px * c.radius / zb;
    const double clearance = capsuleClearance(c, boxes, cc.table_height);
    const cv::Scalar base = c.onBody() ? kBodyColour : c.role == ArmRole::camera ? kCameraArm : kToolArm;
    Shape s;
    s.depth = 0.5 * (za + zb);
    s.fill = clearance < 0 ? kContact : clearance <= cc.security + 0.001 ? kHeldOff : base;
    s.edge = shaded(s.fill, 0.55);
    const Eigen::Vector2d d = b - a;
    if (d.norm() > 1e-6) {
      const Eigen::Vector2d n = Eigen::Vector2d(-d.y(), d.x()).normalized();
      s.polygon = {fixedPoint(a + ra * n), fixedPoint(b + rb * n), fixedPoint(b - rb * n),
                   fixedPoint(a - ra * n)};
    }
    s.discs = {{fixedPoint(a), static_cast<int>(std::lround(ra * kScale))},
               {fixedPoint(b), static_cast<int>(std::lround(rb * kScale))}};
    shapes.push_back(std::move(s));
  }
}

void ScenePicture::Impl::Painter::paint() {
  std::sort(shapes.begin(), shapes.end(), [](const Shape& x, const Shape& y) { return x.depth > y.depth; });
  for (const Shape& s : shapes) {
    for (const auto& [centre, radius] : s.discs) {
      cv::circle(p, centre, radius, s.fill, cv::FILLED, cv::LINE_AA, kShift);
      cv::circle(p, centre, radius, s.edge, 1, cv::LINE_AA, kShift);
    }
    if (s.polygon.size() >= 3) {
      cv::fillConvexPoly(p, s.polygon, s.fill, cv::LINE_AA, kShift);
      if (s.discs.empty()) cv::polylines(p, s.polygon, true, s.edge, 1, cv::LINE_AA, kShift);
    }
  }
}

void ScenePicture::Impl::Painter::overlays(const OutputTick& k, const Eigen::Isometry3d& bMc) {
  // On top: the tool's whole path (up to this moment darker), the camera's frustum.
  for (size_t i = 1; i < m.path.size(); ++i) {
    const Eigen::Vector2d a = px(m.path[i - 1]), b = px(m.path[i]);
    if (!a.allFinite() || !b.allFinite()) continue;
    const bool done = static_cast<double>(i * Impl::kPathStride) <= static_cast<double>(k.k);
    cv::line(p, fixedPoint(a), fixedPoint(b), done ? kPath : shaded(kPath, 3.5), 2, cv::LINE_AA, kShift);
  }
  const Eigen::Vector2d eye_px = px(bMc.translation());
  const double corners[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  Eigen::Vector2d far[4];
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d ray((corners[i][0] * m.camera.width - m.camera.u0) / m.camera.px,
                              (corners[i][1] * m.camera.height - m.camera.v0) / m.camera.py, 1.0);
    far[i] = px(bMc * (0.3 * ray));
  }
  for (int i = 0; i < 4; ++i) {
    if (!eye_px.allFinite() || !far[i].allFinite() || !far[(i + 1) % 4].allFinite()) continue;
    cv::line(p, fixedPoint(eye_px), fixedPoint(far[i]), kFrustum, 1, cv::LINE_AA, kShift);
    cv::line(p, fixedPoint(far[i]), fixedPoint(far[(i + 1) % 4]), kFrustum, 1, cv::LINE_AA, kShift);
  }
  const Eigen::Vector2d tcp = px(k.tcp_b);
  if (tcp.allFinite())
    cv::circle(p, fixedPoint(tcp), 4 << kShift, bgr(250, 210, 0), cv::FILLED, cv::LINE_AA, kShift);
}

void ScenePicture::Impl::panel(cv::Mat& image, int index, const OutputTick& k,
                               const std::string& caption) const {
  const cv::Rect area(index * kScenePanelWidth, 0, kScenePanelWidth, kScenePanelHeight + kSceneCaptionHeight);
  cv::Mat p = image(area);
  p.setTo(kBackground);
  Painter painter(*this, p);
  const CollisionConfig& cc = sc.controller.collision_config;
  painter.table(std::isfinite(cc.table_height) ? cc.table_height : 0.0);
  model.update(k.q, k.qd);
  const Eigen::Isometry3d bMc = model.bMc();
  std::vector<std::vector<Eigen::Vector3d>> boxes;
  painter.objects(k, bMc, boxes);
  painter.capsules(boxes, cc);
  painter.paint();
  painter.overlays(k, bMc);
  cv::rectangle(p, cv::Rect(0, 0, kScenePanelWidth, kSceneCaptionHeight), bgr(232, 232, 236), cv::FILLED);
  cv::putText(p, caption, {8, 19}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kText, 1, cv::LINE_AA);
  cv::line(p, {kScenePanelWidth - 1, 0}, {kScenePanelWidth - 1, p.rows - 1}, bgr(200, 200, 204), 1);
}

void ScenePicture::write(const std::string& png) const {
  const Impl& m = *impl_;
  if (!m.have_first) throw std::runtime_error(png + ": no tick to draw");
  cv::Mat image(kScenePanelHeight + kSceneCaptionHeight, 3 * kScenePanelWidth, CV_8UC3);
  char text[160];
  std::snprintf(text, sizeof text, "t = %.1f s  start, state %s", m.first.t, letter(m.first.out.state));
  m.panel(image, 0, m.first, text);
  if (m.min_margin < kRiskMargin) {
    std::snprintf(text, sizeof text, "t = %.1f s  deepest occlusion risk: %s %.0f px", m.risk.t,
                  m.min_margin < 0 ? "hidden," : "margin", m.min_margin);
    m.panel(image, 1, m.risk, text);
  } else if (std::isfinite(m.min_arm)) {
    std::snprintf(text, sizeof text, "t = %.1f s  the arms closest: %.1f cm", m.closest.t, 100 * m.min_arm);
    m.panel(image, 1, m.closest, text);
  } else {
    std::snprintf(text, sizeof text, "t = %.1f s  the arms never within reach of each other", m.closest.t);
    m.panel(image, 1, m.closest, text);
  }
  std::snprintf(text, sizeof text, "t = %.1f s  end, state %s", m.last.t, letter(m.last.out.state));
  m.panel(image, 2, m.last, text);
  if (!cv::imwrite(png, image)) throw std::runtime_error(png + ": cannot write the scene picture");
}

}  // namespace clearview::app
