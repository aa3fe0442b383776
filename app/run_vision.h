#pragma once
/// \file run_vision.h
/// What the controller sees of the world in a run, from the scenario's VisionSource (app/vision_source.h:
/// the simulated world's truth projected with pixel noise, the synthetic camera and the tracker in its
/// thread, or a live camera and the tracker, real time only). A simulated source's frames are captured at
/// the vision rate and delivered after the vision latency; every frame is propagated with the camera's
/// motion until the next.

#include "core/observation.h"

#include <Eigen/Core>

#include <chrono>
#include <memory>

template <class Type>
class vpImage;

namespace clearview {
class DualArmModel;
}

namespace clearview::app {

struct Scenario;
struct VisionFigures;

class RunVision {
 public:
  /// `realtime`: the run keeps real-time pace (a live camera needs it); `wall0` its start.
  RunVision(const Scenario& scenario, bool realtime, std::chrono::steady_clock::time_point wall0);
  ~RunVision();

  /// The tick at time t: captures (at the vision rate), delivers what the latency lets through, propagates
  /// the rest. Both models hold the robot's state of this tick: `world` as simulated (the camera's true
  /// mount: camera.mount_error), `belief` as the controller has it (the robot file's, or camera.mount's).
  void step(double t, double dt, const DualArmModel& world, const DualArmModel& belief);
  /// The latest delivered measurements, propagated to the last step.
  const Observation& current() const;
  /// The synthetic camera's latest image (rendered vision), else null.
  const vpImage<unsigned char>* image() const;
  /// The last step() captured a new image.
  bool newImage() const;
  /// A click in the live window on a tag makes that tag's object the goal.
  void pick(const Eigen::Vector2d& click);
  /// The vision's figures of summary.json (the lost ticks: of the ticks stepped so far).
  VisionFigures figures() const;

 private:
  void advance(double t, double dt, const DualArmModel& world, const DualArmModel& belief);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace clearview::app
