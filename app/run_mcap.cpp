#include "app/run_mcap.h"

#include "app/mcap_writer.h"
#include "app/scenario.h"
#include "app/scene_picture.h"
#include "clearview.pb.h"
#include "foxglove.pb.h"
#include "robots/dual_arm_model.h"
#include "servo/collision_constraint.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <visp3/core/vpImage.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>
#include <vector>

namespace clearview::app {
namespace {

namespace pb = google::protobuf;

/// The schema data of an MCAP protobuf channel: a FileDescriptorSet holding the message's file and every
/// file it imports, each after its imports.
std::string descriptorSet(const pb::Descriptor* message) {
  pb::FileDescriptorSet set;
  std::set<std::string> added;
  auto add = [&](auto&& self, const pb::FileDescriptor* file) -> void {
    if (!added.insert(file->name()).second) return;
    for (int i = 0; i < file->dependency_count(); ++i)
      self(self, file->dependency(i));
    file->CopyTo(set.add_file());
  };
  add(add, message->file());
  return set.SerializeAsString();
}

std::uint64_t nanoseconds(double t) {
  return t <= 0 ? 0 : static_cast<std::uint64_t>(std::llround(t * 1e9));
}

void stamp(pb::Timestamp* ts, double t) {
  const std::uint64_t ns = nanoseconds(t);
  ts->set_seconds(static_cast<std::int64_t>(ns / 1000000000ULL));
  ts->set_nanos(static_cast<std::int32_t>(ns % 1000000000ULL));
}

void set(foxglove::Vector3* v, const Eigen::Vector3d& p) {
  v->set_x(p.x());
  v->set_y(p.y());
  v->set_z(p.z());
}
void set(foxglove::Point3* v, const Eigen::Vector3d& p) {
  v->set_x(p.x());
  v->set_y(p.y());
  v->set_z(p.z());
}
void set(foxglove::Quaternion* q, const Eigen::Quaterniond& r) {
  q->set_x(r.x());
  q->set_y(r.y());
  q->set_z(r.z());
  q->set_w(r.w());
}
void set(foxglove::Pose* pose, const Eigen::Vector3d& p,
         const Eigen::Quaterniond& r = Eigen::Quaterniond::Identity()) {
  set(pose->mutable_position(), p);
  set(pose->mutable_orientation(), r);
}
void set(foxglove::Color* c, double r, double g, double b, double a) {
  c->set_r(r);
  c->set_g(g);
  c->set_b(b);
  c->set_a(a);
}
void set(foxglove::Point2* p, const Eigen::Vector2d& uv) {
  p->set_x(uv.x());
  p->set_y(uv.y());
}

/// +inf and NaN ("not measured") both NaN: the plots leave a gap rather than scale to infinity.
double finite(double v) {
  return std::isfinite(v) ? v : NAN;
}

struct Rgba {
  double r, g, b, a;
};
constexpr Rgba kCapsule{0.55, 0.6, 0.7, 0.9}, kNear{0.95, 0.85, 0.2, 0.9}, kHeldOff{1.0, 0.55, 0.1, 0.95},
    kContact{0.9, 0.1, 0.1, 1.0}, kWorldBox{0.6, 0.45, 0.3, 0.85}, kMeasuredBox{0.2, 0.5, 1.0, 0.3},
    kGoal{0.2, 0.75, 0.3, 0.85}, kTable{0.8, 0.8, 0.78, 1.0}, kFrustum{0.1, 0.8, 0.9, 1.0},
    kShadow{0.6, 0.3, 0.9, 0.5};
void set(foxglove::Color* c, const Rgba& k) {
  set(c, k.r, k.g, k.b, k.a);
}

}  // namespace

struct RunMcap::Impl {
  Impl(const RunMcapConfig& c, const CameraIntrinsics& cam)
      : config(c), camera(cam), model(loadRobotModel(*c.scenario)), writer(c.file, McapWriter::Options()) {
    auto channel = [&](const pb::Descriptor* d, const std::string& topic) {
      return writer.addChannel(writer.addSchema(d->full_name(), "protobuf", descriptorSet(d)), topic,
                               "protobuf");
    };
    tf = channel(foxglove::FrameTransforms::descriptor(), "/tf");
    scene = channel(foxglove::SceneUpdate::descriptor(), "/scene");
    if (c.images) image = channel(foxglove::CompressedImage::descriptor(), "/camera/image");
    calibration = channel(foxglove::CameraCalibration::descriptor(), "/camera/calibration");
    annotations = channel(foxglove::ImageAnnotations::descriptor(), "/camera/annotations");
    controller = channel(clearview::ControllerState::descriptor(), "/controller");
    operator_ = channel(clearview::OperatorState::descriptor(), "/operator");
  }

  void write(std::uint16_t ch, double t, const pb::Message& m) {
    m.SerializeToString(&buffer);
    writer.write(ch, nanoseconds(t), nanoseconds(t), buffer);
  }

  void frames(const OutputTick& k);
  void sceneUpdate(const OutputTick& k);
  /// sceneUpdate()'s entities: the world; the objects as measured; the robot's capsules; the frustum.
  void sceneWorld(foxglove::SceneUpdate& msg, const OutputTick& k);
  void sceneMeasured(foxglove::SceneUpdate& msg, const OutputTick& k);
  void sceneCapsules(foxglove::SceneUpdate& msg, const OutputTick& k);
  void sceneFrustum(foxglove::SceneUpdate& msg, const OutputTick& k);
  void cameraImage(const OutputTick& k, const vpImage<unsigned char>* img);
  void cameraCalibration(double t);
  void imageAnnotations(const OutputTick& k);
  void figures(const OutputTick& k);

  RunMcapConfig config;
  CameraIntrinsics camera;
  DualArmModel model;
  McapWriter writer;
  std::uint16_t tf = 0, scene = 0, image = 0, calibration = 0, annotations = 0, controller = 0, operator_ = 0;
  double next_tf = 0, next_scene = 0, next_annotations = 0, next_calibration = 0;
  std::string buffer;
  std::vector<PlacedCapsule> capsules;
  std::vector<std::vector<Eigen::Vector3d>> box_vertices;
  std::vector<uchar> png;
};

RunMcap::RunMcap(const RunMcapConfig& config, const CameraIntrinsics& camera) {
  if (!config.scenario) throw std::logic_error("RunMcap: no scenario");
  impl_ = std::make_unique<Impl>(config, camera);
}

RunMcap::~RunMcap() = default;

void RunMcap::tick(const OutputTick& k, const vpImage<unsigned char>* image) {
  Impl& m = *impl_;
  m.model.update(k.q, k.qd);
  if (k.t + 1e-9 >= m.next_tf || k.last) {
    m.frames(k);
    m.next_tf += 1.0 / m.config.tf_rate_hz;
  }
  if (k.t + 1e-9 >= m.next_scene || k.last) {
    m.sceneUpdate(k);
    m.next_scene += 1.0 / m.config.scene_rate_hz;
  }
  if (image && m.config.images) m.cameraImage(k, image);
  if (image || k.t + 1e-9 >= m.next_calibration) {
    m.cameraCalibration(k.t);
    m.next_calibration = k.t + 1.0;
  }
  if (k.t + 1e-9 >= m.next_annotations || k.last) {
    m.imageAnnotations(k);
    m.next_annotations += 1.0 / m.config.vision_rate_hz;
  }
  m.figures(k);
}

void RunMcap::close() {
  impl_->writer.close();
}

void RunMcap::Impl::frames(const OutputTick& k) {
  foxglove::FrameTransforms msg;
  auto add = [&](const std::string& child, const Eigen::Isometry3d& bMx) {
    foxglove::FrameTransform* f = msg.add_transforms();
    stamp(f->mutable_timestamp(), k.t);
    f->set_parent_frame_id("base");
    f->set_child_frame_id(child);
    set(f->mutable_translation(), bMx.translation());
    set(f->mutable_rotation(), Eigen::Quaterniond(bMx.rotation()));
  };
  for (ArmRole role : {ArmRole::camera, ArmRole::tool}) {
    const std::string arm = role == ArmRole::camera ? "camera_arm" : "tool_arm";
    for (int i = 0; i < kArmDof; ++i)
      add(arm + "/link" + std::to_string(i + 1), model.bMj(role, i));
    add(arm + "/tcp", model.bMtcp(role));
  }
  add("camera", model.bMc());  // the optical frame: z along the view, x right, y down in the image
  write(tf, k.t, msg);
}

namespace {

/// A scene entity of the update at time t, in `frame` (base: the world's; another: locked to it).
foxglove::SceneEntity* addEntity(foxglove::SceneUpdate& msg, double t, const std::string& id,
                                 const std::string& frame = "base") {
  foxglove::SceneEntity* e = msg.add_entities();
  stamp(e->mutable_timestamp(), t);
  e->set_frame_id(frame);
  e->set_id(id);
  e->set_frame_locked(frame != "base");
  return e;
}

void addCube(foxglove::SceneEntity* e, const Eigen::Vector3d& centre, const Eigen::Vector3d& size,
             const Rgba& colour) {
  foxglove::CubePrimitive* c = e->add_cubes();
  set(c->mutable_pose(), centre);
  set(c->mutable_size(), size);
  set(c->mutable_color(), colour);
}

}  // namespace

void RunMcap::Impl::sceneUpdate(const OutputTick& k) {
  foxglove::SceneUpdate msg;
  sceneWorld(msg, k);
  sceneMeasured(msg, k);
  sceneCapsules(msg, k);
  sceneFrustum(msg, k);
  write(scene, k.t, msg);
}

/// The table, the goal, and the world's boxes (a simulated robot's ground truth) with their vertices for
/// the capsules' clearance.
void RunMcap::Impl::sceneWorld(foxglove::SceneUpdate& msg, const OutputTick& k) {
  const Scenario& sc = *config.scenario;
  const CollisionConfig& cc = sc.controller.collision_config;
  if (std::isfinite(cc.table_height))
    addCube(addEntity(msg, k.t, "table"), Eigen::Vector3d(0.4, 0.0, cc.table_height - 0.005),
            Eigen::Vector3d(0.9, 1.2, 0.01), kTable);
  addCube(addEntity(msg, k.t, "goal"), sc.goal.centreAt(k.t), sc.goal.size, kGoal);

  box_vertices.resize(config.world_truth ? sc.occluders.size() : 0);
  for (std::size_t i = 0; i < box_vertices.size(); ++i) {
    const SimBox& b = sc.occluders[i];
    b.verticesAt(k.t, box_vertices[i]);
    foxglove::SceneEntity* e = addEntity(msg, k.t, "world/" + b.name);
    addCube(e, b.centreAt(k.t), b.size, kWorldBox);
    foxglove::KeyValuePair* kv = e->add_metadata();
    kv->set_key("source");
    kv->set_value("world");
  }
}

void RunMcap::Impl::sceneMeasured(foxglove::SceneUpdate& msg, const OutputTick& k) {
  // As the controller measured them: the bounding box of each object's whole measured solid, base frame.
  const Eigen::Isometry3d bMc = model.bMc();
  for (int i = 0; i < k.measured_count; ++i) {
    const ObservedSolid& s = k.measured[static_cast<std::size_t>(i)];
    foxglove::SceneEntity* e = addEntity(msg, k.t, "measured/" + std::to_string(i));
    if (s.count == 0) continue;  // no pose: an empty entity clears the last one
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
    foxglove::LinePrimitive* shadow = e->add_lines();
    shadow->set_type(foxglove::LinePrimitive::LINE_LIST);
    shadow->set_thickness(0.002);
    set(shadow->mutable_pose(), Eigen::Vector3d::Zero());
    set(shadow->mutable_color(), kShadow);
    const Eigen::Vector3d eye = bMc.translation();
    for (int j = 0; j < s.count; ++j) {
      const Eigen::Vector3d p = bMc * s.points_c[static_cast<std::size_t>(j)];
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
      // The occlusion region the constraint guards: behind the object, seen from the camera.
      set(shadow->add_points(), p);
      set(shadow->add_points(), p + 0.3 * (p - eye).normalized());
    }
    addCube(e, 0.5 * (lo + hi), (hi - lo).cwiseMax(1e-3), kMeasuredBox);
    foxglove::KeyValuePair* kv = e->add_metadata();
    kv->set_key("uncertainty_m");
    kv->set_value(std::to_string(s.uncertainty));
  }
}

void RunMcap::Impl::sceneCapsules(foxglove::SceneUpdate& msg, const OutputTick& k) {
  const CollisionConfig& cc = config.scenario->controller.collision_config;
  // The robot's capsules, coloured by their clearance from the world's boxes and the table: in contact,
  // held off (at d_s), near (within d_i), clear.
  capsules.clear();
  placeRobotCapsules(model, capsules);
  foxglove::SceneEntity* body = addEntity(msg, k.t, "robot/capsules");
  for (const PlacedCapsule& c : capsules) {
    const double d = capsuleClearance(c, box_vertices, cc.table_height);
    const Rgba& colour = d < 0                      ? kContact
                         : d <= cc.security + 0.001 ? kHeldOff
                         : d < cc.influence         ? kNear
                                                    : kCapsule;
    const Eigen::Vector3d axis = c.b - c.a;
    const double length = axis.norm();
    const Eigen::Quaterniond along =
        length > 1e-9 ? Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis / length)
                      : Eigen::Quaterniond::Identity();
    if (length > 1e-9) {
      foxglove::CylinderPrimitive* cyl = body->add_cylinders();
      set(cyl->mutable_pose(), 0.5 * (c.a + c.b), along);
      set(cyl->mutable_size(), Eigen::Vector3d(2 * c.radius, 2 * c.radius, length));
      cyl->set_bottom_scale(1.0);
      cyl->set_top_scale(1.0);
      set(cyl->mutable_color(), colour);
    }
    for (const Eigen::Vector3d& end : {c.a, c.b}) {
      foxglove::SpherePrimitive* s = body->add_spheres();
      set(s->mutable_pose(), end);
      set(s->mutable_size(), Eigen::Vector3d::Constant(2 * c.radius));
      set(s->mutable_color(), colour);
    }
  }
}

void RunMcap::Impl::sceneFrustum(foxglove::SceneUpdate& msg, const OutputTick& k) {
  // The camera's frustum to 0.35 m, in its own frame.
  foxglove::SceneEntity* fr = addEntity(msg, k.t, "camera/frustum", "camera");
  foxglove::LinePrimitive* lines = fr->add_lines();
  lines->set_type(foxglove::LinePrimitive::LINE_LIST);
  lines->set_thickness(0.002);
  set(lines->mutable_pose(), Eigen::Vector3d::Zero());
  set(lines->mutable_color(), kFrustum);
  constexpr double depth = 0.35;
  const Eigen::Vector2d corners[4] = {{0, 0},
                                      {double(camera.width), 0},
                                      {double(camera.width), double(camera.height)},
                                      {0, double(camera.height)}};
  Eigen::Vector3d far[4];
  for (int i = 0; i < 4; ++i)
    far[i] = depth * Eigen::Vector3d((corners[i].x() - camera.u0) / camera.px,
                                     (corners[i].y() - camera.v0) / camera.py, 1.0);
  for (int i = 0; i < 4; ++i) {
    set(lines->add_points(), Eigen::Vector3d::Zero());
    set(lines->add_points(), far[i]);
    set(lines->add_points(), far[i]);
    set(lines->add_points(), far[(i + 1) % 4]);
  }
}

void RunMcap::Impl::cameraImage(const OutputTick& k, const vpImage<unsigned char>* img) {
  const cv::Mat view(static_cast<int>(img->getHeight()), static_cast<int>(img->getWidth()), CV_8UC1,
                     img->bitmap);
  // PNG at a low compression level: the output thread's time matters more than a few kB.
  if (!cv::imencode(".png", view, png, {cv::IMWRITE_PNG_COMPRESSION, 1}))
    throw std::runtime_error(config.file + ": the camera image of t = " + std::to_string(k.t) +
                             " s cannot be encoded as PNG");
  foxglove::CompressedImage msg;
  stamp(msg.mutable_timestamp(), k.t);
  msg.set_frame_id("camera");
  msg.set_data(png.data(), png.size());
  msg.set_format("png");
  write(image, k.t, msg);
}

void RunMcap::Impl::cameraCalibration(double t) {
  foxglove::CameraCalibration msg;
  stamp(msg.mutable_timestamp(), t);
  msg.set_frame_id("camera");
  msg.set_width(static_cast<std::uint32_t>(camera.width));
  msg.set_height(static_cast<std::uint32_t>(camera.height));
  msg.set_distortion_model("plumb_bob");  // the intrinsics are distortion-free: D all zero
  for (int i = 0; i < 5; ++i)
    msg.add_d(0.0);
  for (double v : {camera.px, 0.0, camera.u0, 0.0, camera.py, camera.v0, 0.0, 0.0, 1.0})
    msg.add_k(v);
  for (double v : {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0})
    msg.add_r(v);
  for (double v : {camera.px, 0.0, camera.u0, 0.0, 0.0, camera.py, camera.v0, 0.0, 0.0, 0.0, 1.0, 0.0})
    msg.add_p(v);
  write(calibration, t, msg);
}

void RunMcap::Impl::imageAnnotations(const OutputTick& k) {
  foxglove::ImageAnnotations msg;
  stamp(msg.mutable_timestamp(), k.t);
  const FeatureSnapshot& f = k.out.features;
  auto circle = [&](const Eigen::Vector2d& uv, double diameter, const Rgba& colour, const char* what) {
    if (!uv.allFinite()) return;
    foxglove::CircleAnnotation* c = msg.add_circles();
    stamp(c->mutable_timestamp(), k.t);
    set(c->mutable_position(), uv);
    c->set_diameter(diameter);
    c->set_thickness(2);
    set(c->mutable_fill_color(), 0, 0, 0, 0);
    set(c->mutable_outline_color(), colour);
    foxglove::KeyValuePair* kv = c->add_metadata();
    kv->set_key("what");
    kv->set_value(what);
  };
  auto outline = [&](const Eigen::Vector2d* points, int n, const Rgba& colour) {
    if (n < 2) return;
    foxglove::PointsAnnotation* p = msg.add_points();
    stamp(p->mutable_timestamp(), k.t);
    p->set_type(foxglove::PointsAnnotation::LINE_LOOP);
    for (int i = 0; i < n; ++i)
      set(p->add_points(), points[i]);
    set(p->mutable_outline_color(), colour);
    set(p->mutable_fill_color(), colour.r, colour.g, colour.b, 0.15);
    p->set_thickness(2);
  };
  circle(k.tool_uv, 10, {1, 1, 0, 1}, "tool");
  circle(f.tool_reference, 14, {1, 1, 0, 0.6}, "tool reference");
  circle(f.goal_reference, 14, kGoal, "goal reference");
  circle(f.occluder_reference, 14, kShadow, "occluder reference");
  if (f.goal_seen) outline(f.goal.data(), f.goal_count, kGoal);
  for (int i = 0; i < f.occluder_count; ++i) {
    const FeatureSnapshot::Outline& o = f.occluders[static_cast<std::size_t>(i)];
    outline(o.hull.data(), o.size, i == f.occluder ? Rgba{0.9, 0.2, 0.9, 1} : kShadow);
  }
  foxglove::TextAnnotation* text = msg.add_texts();
  stamp(text->mutable_timestamp(), k.t);
  set(text->mutable_position(), Eigen::Vector2d(8, 20));
  text->set_text(std::string("state ") + letter(k.out.state) + (k.out.sliding ? "  held off" : "") +
                 (k.occluded ? "  HIDDEN" : "") + (k.collision ? "  CONTACT" : ""));
  text->set_font_size(14);
  set(text->mutable_text_color(), 1, 1, 1, 1);
  set(text->mutable_background_color(), 0, 0, 0, 0.6);
  write(annotations, k.t, msg);
}

void RunMcap::Impl::figures(const OutputTick& k) {
  const ControlOutput& o = k.out;
  clearview::ControllerState c;
  stamp(c.mutable_timestamp(), k.t);
  c.set_state(letter(o.state));
  c.set_state_index(static_cast<int>(o.state));
  c.set_fov_margin_px(finite(o.fov_margin));
  c.set_occlusion_margin_px(finite(o.occlusion_margin));
  c.set_true_occlusion_margin_px(finite(k.true_margin));
  c.set_path_clearance_px(finite(o.path_clearance));
  c.set_qp_rows(o.qp_rows);
  c.set_qp_status(toString(o.qp.status));
  c.set_qp_fallback(o.qp.fallback != QpFallback::none);
  c.set_solve_us(o.qp.solve_us);
  c.set_build_us(o.build_us);
  c.set_collision_rows(o.collision_rows);
  c.set_min_arm_distance_m(finite(o.min_arm_distance));
  c.set_min_object_distance_m(finite(o.min_object_distance));
  c.set_true_min_distance_m(finite(k.true_min_distance));
  c.set_sliding(o.sliding);
  c.set_no_way_round(o.no_way_round);
  c.set_holding(o.holding);
  c.set_stalled(k.stalled);
  c.set_collision(k.collision);
  c.set_occluded(k.occluded);
  c.set_operator_release(o.operator_release);
  c.set_occlusion_yield(o.occlusion_yield);
  c.set_servo_lag_ms(1000.0 * o.servo_lag_s);
  c.set_slide_speed(o.slide_speed);
  c.set_slide_object(o.slide_object);
  write(controller, k.t, c);

  clearview::OperatorState op;
  stamp(op.mutable_timestamp(), k.t);
  set(op.mutable_master_velocity(), k.master_velocity_c);
  set(op.mutable_tcp_velocity(), k.tcp_velocity_c);
  op.set_master_speed(k.master_velocity_c.norm());
  op.set_tcp_speed(k.tcp_velocity_c.norm());
  set(op.mutable_tcp_position(), k.tcp_b);
  write(operator_, k.t, op);
}

}  // namespace clearview::app
