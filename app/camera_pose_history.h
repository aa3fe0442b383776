#pragma once
/// \file camera_pose_history.h
/// The camera poses of the last ticks, to move a measurement from its capture time to now.

#include <Eigen/Geometry>

#include <vector>

namespace clearview::app {

/// The believed camera pose of the recent ticks. With vision.propagation = exact a measurement captured at
/// a past time is moved to now by the camera's motion since then (exact for a still object; a moving one's
/// known velocity on top), not by the camera's velocity of now times the measurement's age: with the camera
/// arm's accelerations changing from tick to tick, that first-order step put a frame delivered after 100 ms
/// up to 7.3 px off the truth (docs/occlusion-constraint.md, "A late frame, moved by the camera's motion
/// since its capture").
///
/// A ring of `capacity` poses, allocated once: the 250 Hz loop does not allocate.
class CameraPoseHistory {
 public:
  explicit CameraPoseHistory(int capacity);
  /// The pose at tick time t, after every pose pushed before (the oldest is dropped when full).
  void push(double t, const Eigen::Isometry3d& bMc);
  /// The pose at time t: a tick's own, else interpolated between the ticks around it (a real camera's
  /// stamps fall between ticks), the oldest kept for an older t and the newest for a later one.
  Eigen::Isometry3d at(double t) const;
  int size() const { return count_; }

 private:
  struct Stamped {
    double t = 0.0;
    Eigen::Isometry3d bMc = Eigen::Isometry3d::Identity();
  };
  const Stamped& nth(int i) const { return ring_[static_cast<size_t>((first_ + i) % capacity())]; }
  int capacity() const { return static_cast<int>(ring_.size()); }
  std::vector<Stamped> ring_;
  int first_ = 0, count_ = 0;
};

}  // namespace clearview::app
