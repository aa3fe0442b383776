#pragma once
/// \file vision_source.h
/// Where a run's camera frames come from: one class per vision.source (VisionSourceKind), chosen once, by
/// makeVisionSource(). RunVision (app/run_vision.h) drives it: a simulated source's frames are captured at
/// the vision rate and delivered after the vision latency; a live camera's frames are polled.

#include "core/observation.h"
#include "tracking/vision_thread.h"

#include <Eigen/Core>

#include <chrono>
#include <memory>
#include <optional>

template <class Type>
class vpImage;

namespace clearview {
class DualArmModel;
}

namespace clearview::app {

struct Scenario;
struct VisionFigures;

class VisionSource {
 public:
  virtual ~VisionSource() = default;
  /// True: frames come from capture() and deliver(), in simulated time; false: from poll(), in real time.
  virtual bool simulated() const = 0;
  /// Takes the frame of time t: its measurements now (truth), or at deliver() (the rendered camera's
  /// tracker). `world`: the simulated robot (the camera's true mount); `belief`: the controller's model.
  virtual void capture(double t, const DualArmModel& world, const DualArmModel& belief, Observation& frame) {
    (void)t, (void)world, (void)belief, (void)frame;
  }
  /// The frame captured at `captured` as it reaches the controller.
  virtual void deliver(double captured, Observation& frame) { (void)captured, (void)frame; }
  /// Whether each object should be found now (mergeObservation's expectation).
  virtual Expected expected(const DualArmModel& world, const DualArmModel& belief, double t) = 0;
  /// A live camera's newest frame, if one came since the last call.
  virtual std::optional<Observation> poll() { return std::nullopt; }
  /// Whether the last delivered frame could show a tag of each object, wholly and unhidden (by the
  /// simulated world's truth; the rendered camera only).
  virtual const Expected* detectable() const { return nullptr; }
  /// The camera's latest image; null for a source without one (truth).
  virtual const vpImage<unsigned char>* image() const { return nullptr; }
  /// A click in the live window on a tag makes that tag's object the goal.
  virtual void pick(const Eigen::Vector2d& click) { (void)click; }
  /// The tracker's (and the renderer's) times of summary.json.
  virtual void summarizeTimings(VisionFigures& figures) const { (void)figures; }
};

/// The source of scenario.vision_source. `realtime`: the run keeps real-time pace (a live camera needs it:
/// std::invalid_argument otherwise); `wall0` its start.
std::unique_ptr<VisionSource> makeVisionSource(const Scenario& scenario, bool realtime,
                                               std::chrono::steady_clock::time_point wall0);

}  // namespace clearview::app
