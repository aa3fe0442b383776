#include "app/run_vision.h"

#include "app/camera_pose_history.h"
#include "app/run_summary.h"
#include "app/scenario.h"
#include "app/vision_source.h"
#include "core/statistics.h"
#include "robots/dual_arm_model.h"
#include "servo/image_point.h"
#include "servo/latency_predictor.h"
#include "tracking/vision_thread.h"

#include <algorithm>
#include <cmath>
#include <deque>

namespace clearview::app {
namespace {

/// A camera frame's measurements, stamped with its capture time.
struct Frame {
  double time = 0;
  Observation observation;
};

/// vision.propagation = first-order (the default): moves the measured points by their image motion over dt
/// (the camera's velocity of now through the interaction matrix, and the occluder's known velocity).
void propagateFirstOrder(const DualArmModel& model, const CameraIntrinsics& cam, Observation& obs,
                         double dt) {
  auto advance = [&](ObservedPoint& p, const Eigen::Vector3d& b_velocity) {
    if (!p.valid) return;
    const Eigen::Vector2d xy = cam.toNormalized(p.uv);
    const Eigen::Vector3d cP(xy.x() * p.depth, xy.y() * p.depth, p.depth);
    const Eigen::Vector3d Pdot = cameraFrameVelocity(model, cP, b_velocity);
    p.uv += imageRate(cam, cP, Pdot) * dt;
    p.depth += Pdot.z() * dt;
    // A held point the camera has come up to (or passed) is no longer a measurement.
    if (!(p.depth > 0.02) || !p.uv.allFinite()) p.valid = false;
  };
  // The whole solid moves as the camera does (a point behind the camera too: the solid is not an image).
  const Vector6d& v = model.cameraVelocity();
  const Eigen::Matrix3d cRb = model.bMc().linear().transpose();
  auto advanceSolid = [&](ObservedSolid& s, const Eigen::Vector3d& b_velocity) {
    for (int i = 0; i < s.count; ++i) {
      Eigen::Vector3d& cP = s.points_c[i];
      cP += (-v.head<3>() - v.tail<3>().cross(cP) + cRb * b_velocity) * dt;
    }
  };
  for (int i = 0; i < obs.goal_count; ++i)
    advance(obs.goal[i], Eigen::Vector3d::Zero());
  advanceSolid(obs.goal_solid, Eigen::Vector3d::Zero());
  for (int k = 0; k < obs.occluder_count; ++k) {
    for (int i = 0; i < obs.occluders[k].count; ++i)
      advance(obs.occluders[k].vertices[i], obs.occluders[k].velocity);
    advanceSolid(obs.occluders[k].solid, obs.occluders[k].velocity);
  }
}

/// Moves measurements taken with the camera where it was at `from` to where it is at `to`: how the 250 Hz
/// loop uses 20 Hz measurements. vision.propagation = exact: by the camera's motion between the two
/// (CameraPoseHistory); first-order: by its velocity at `to` times `age` (the time between, as the caller
/// has it: a tick's dt to the bit).
void propagate(const Scenario& sc, const DualArmModel& model, const CameraPoseHistory& poses,
               Observation& obs, double from, double to, double age) {
  if (sc.vision_exact_propagation)
    obs = LatencyPredictor::moveObservation(obs, sc.camera, poses.at(from), poses.at(to), age);
  else
    propagateFirstOrder(model, sc.camera, obs, age);
}

/// How far each delivered frame's goal vertices are from the simulated world's truth at delivery (px; not
/// for a real camera, whose world the scenario does not know), and how often the
/// goal and the occluder were found.
/// With rendered vision, also how often each could have been found (a tag wholly in view and unhidden).
struct VisionErrors {
  std::vector<double> goal_px;
  /// Per delivered frame and measured object: its position in the base frame as the controller's model
  /// puts it (the believed camera mount) against the world's (m).
  std::vector<double> object_position_m;
  long frames = 0, goal_seen = 0, occluder_seen = 0;
  long goal_detectable = 0, occluder_detectable = 0;
  long goal_found_when_detectable = 0, occluder_found_when_detectable = 0;
};

void recordVisionFrame(const DualArmModel& model, const Scenario& sc, double t, const Observation& obs,
                       bool against_truth, VisionErrors& errors, const Expected* detectable = nullptr) {
  const auto goal = sc.goal.topFaceAt(t);
  const Eigen::Isometry3d cMb = model.bMc().inverse();
  ++errors.frames;
  double worst = 0;
  bool seen = false;
  for (int i = 0; i < obs.goal_count && i < static_cast<int>(goal.size()); ++i) {
    if (!obs.goal[i].valid) continue;
    seen = true;
    const CameraIntrinsics::Projection truth = sc.camera.project(cMb * goal[i], 0.0);
    if (against_truth && truth.in_front) worst = std::max(worst, (obs.goal[i].uv - truth.uv).norm());
  }
  if (seen) {
    if (against_truth) errors.goal_px.push_back(worst);
    ++errors.goal_seen;
  }
  // Occluders: a frame counts as seen when any is; detectable and found per (frame, occluder).
  bool any_occluder_seen = false;
  for (int k = 0; k < obs.occluder_count; ++k) {
    bool occluder_seen = false;
    for (int i = 0; i < obs.occluders[k].count; ++i)
      occluder_seen = occluder_seen || obs.occluders[k].vertices[i].valid;
    any_occluder_seen = any_occluder_seen || occluder_seen;
    if (detectable) {
      errors.occluder_detectable += detectable->occluders[k];
      errors.occluder_found_when_detectable += detectable->occluders[k] && occluder_seen;
    }
  }
  if (any_occluder_seen) ++errors.occluder_seen;
  if (detectable) {
    errors.goal_detectable += detectable->goal;
    errors.goal_found_when_detectable += detectable->goal && seen;
  }
}

}  // namespace

struct RunVision::Impl {
  const Scenario& sc;
  std::unique_ptr<VisionSource> source;
  std::deque<Frame> in_flight;  ///< captured, not yet delivered (latency)
  Observation current;          ///< the latest delivered frame, propagated to now
  bool have_observation = false;
  double next_frame = 0.0;
  double latency;
  VisionErrors errors;
  struct {
    long goal = 0, occluder = 0;
  } lost;                  ///< the ticks the observation had lost the goal, any object
  bool new_image = false;  ///< the last step captured one
  /// The believed camera's, tick by tick, back past the oldest measurement still to come (a frame in
  /// flight, or a real camera's lag) by a second.
  CameraPoseHistory poses;
  double last_t = 0.0;  ///< the last step's time

  Impl(const Scenario& scenario, std::unique_ptr<VisionSource> vision)
      : sc(scenario),
        source(std::move(vision)),
        latency(scenario.vision_latency_ms * 1e-3),
        poses(static_cast<int>(std::ceil((latency + 1.0) * scenario.controller.control_rate_hz)) + 2) {}

  void capture(double t, const DualArmModel& world, const DualArmModel& belief) {
    Frame f;
    f.time = t;
    source->capture(t, world, belief, f.observation);
    new_image = source->image() != nullptr;
    f.observation.time = t;
    in_flight.push_back(f);
    next_frame += 1.0 / sc.vision_rate_hz;
  }
};

RunVision::RunVision(const Scenario& sc, bool realtime, std::chrono::steady_clock::time_point wall0)
    : impl_(std::make_unique<Impl>(sc, makeVisionSource(sc, realtime, wall0))) {}

RunVision::~RunVision() = default;

void RunVision::step(double t, double dt, const DualArmModel& world, const DualArmModel& belief) {
  advance(t, dt, world, belief);
  // Counted where the tick's observation is made, once per tick stepped.
  if (impl_->current.goal_lost) ++impl_->lost.goal;
  if (impl_->current.anyOccluderLost()) ++impl_->lost.occluder;
}

void RunVision::advance(double t, double dt, const DualArmModel& world, const DualArmModel& belief) {
  Impl& v = *impl_;
  const DualArmModel& model = belief;  // the measurement side: propagation, the tracker's expectations
  const Scenario& sc = v.sc;
  v.new_image = false;
  v.poses.push(t, model.bMc());
  const double previous = v.last_t;
  v.last_t = t;
  stopStaleVelocities(v.current, t);  // an object held unseen stands still past its velocity's horizon
  if (!v.source->simulated()) {
    if (v.have_observation) propagate(sc, model, v.poses, v.current, previous, t, dt);
    if (auto fresh = v.source->poll()) {
      propagate(sc, model, v.poses, *fresh, fresh->time, t, t - fresh->time);
      recordVisionFrame(model, sc, t, *fresh, /*against_truth=*/false, v.errors);
      mergeObservation(*fresh, sc.vision_lost_timeout_s, Expected(), v.current);
      v.have_observation = true;
    }
    return;
  }
  if (t + 1e-12 >= v.next_frame) v.capture(t, world, belief);
  if (v.have_observation) propagate(sc, model, v.poses, v.current, previous, t, dt);
  while (!v.in_flight.empty() && v.in_flight.front().time + v.latency <= t + 1e-12) {
    Frame& f = v.in_flight.front();
    v.source->deliver(f.time, f.observation);
    propagate(sc, model, v.poses, f.observation, f.time, t, t - f.time);
    recordVisionFrame(world, sc, t, f.observation, /*against_truth=*/true, v.errors, v.source->detectable());
    mergeObservation(f.observation, sc.vision_lost_timeout_s, v.source->expected(world, belief, t),
                     v.current);
    for (int k = 0; k < v.current.occluder_count && k < static_cast<int>(sc.occluders.size()); ++k) {
      const ObservedOccluder& o = v.current.occluders[static_cast<size_t>(k)];
      if (o.lost || o.solid.count == 0) continue;
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (int i = 0; i < o.solid.count; ++i)
        centroid += o.solid.points_c[static_cast<size_t>(i)];
      centroid /= o.solid.count;
      v.errors.object_position_m.push_back(
          (belief.bMc() * centroid - sc.occluders[static_cast<size_t>(k)].centreAt(t)).norm());
    }
    v.in_flight.pop_front();
    v.have_observation = true;
  }
}

const Observation& RunVision::current() const {
  return impl_->current;
}

const vpImage<unsigned char>* RunVision::image() const {
  return impl_->source->image();
}

void RunVision::pick(const Eigen::Vector2d& click) {
  impl_->source->pick(click);
}

bool RunVision::newImage() const {
  return impl_->new_image;
}

VisionFigures RunVision::figures() const {
  VisionFigures sum;
  const Impl& v = *impl_;
  const VisionErrors& e = v.errors;
  sum.source = toString(v.sc.vision_source);
  sum.frames = e.frames;
  sum.goal_error_px_p50 = quantile(e.goal_px, 0.5);
  sum.goal_error_px_max = e.goal_px.empty() ? 0.0 : *std::max_element(e.goal_px.begin(), e.goal_px.end());
  sum.object_position_error_m_p50 = quantile(e.object_position_m, 0.5);
  sum.object_position_error_m_max =
      e.object_position_m.empty() ? 0.0
                                  : *std::max_element(e.object_position_m.begin(), e.object_position_m.end());
  sum.goal_seen_frames = e.goal_seen;
  sum.occluder_seen_frames = e.occluder_seen;
  sum.goal_detectable_frames = e.goal_detectable;
  sum.occluder_detectable_frames = e.occluder_detectable;
  sum.goal_found_when_detectable = e.goal_found_when_detectable;
  sum.occluder_found_when_detectable = e.occluder_found_when_detectable;
  sum.goal_lost_ticks = v.lost.goal;
  sum.occluder_lost_ticks = v.lost.occluder;
  v.source->summarizeTimings(sum);
  return sum;
}

}  // namespace clearview::app
