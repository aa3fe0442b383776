#include "servo/latency_predictor.h"

namespace clearview {

RobotState LatencyPredictor::predict(const RobotState& measured, double dt) const {
  RobotState s = measured;
  const size_t n = pending_.size();
  for (size_t i = 0; i < n; ++i) {
    const JointVector& a = pending_[(head_ + i) % n];
    s.q += s.qd * dt + 0.5 * a * dt * dt;
    s.qd += a * dt;
    s.time += dt;
  }
  return s;
}

JointVector LatencyPredictor::sent(const JointVector& qdd) {
  if (pending_.empty()) return qdd;
  const JointVector executed = pending_[head_];
  pending_[head_] = qdd;
  head_ = (head_ + 1) % pending_.size();
  return executed;
}

Observation LatencyPredictor::moveObservation(const Observation& obs, const CameraIntrinsics& camera,
                                              const Eigen::Isometry3d& bMc_now,
                                              const Eigen::Isometry3d& bMc_then, double horizon) {
  Observation out = obs;
  const Eigen::Isometry3d thenMnow = bMc_then.inverse() * bMc_now;
  auto move = [&](ObservedPoint& p, const Eigen::Vector3d& c_shift) {
    if (!p.valid) return;
    const Eigen::Vector2d xy = camera.toNormalized(p.uv);
    const Eigen::Vector3d c =
        thenMnow * Eigen::Vector3d(xy.x() * p.depth, xy.y() * p.depth, p.depth) + c_shift;
    p = observe(camera, c);  // invalid once behind the camera
  };
  const Eigen::Vector3d no_shift = Eigen::Vector3d::Zero();
  for (int i = 0; i < out.goal_count; ++i)
    move(out.goal[i], no_shift);
  for (int i = 0; i < out.goal_solid.count; ++i)
    out.goal_solid.points_c[i] = thenMnow * out.goal_solid.points_c[i];
  // A known occluder velocity moves its vertices over the horizon too.
  for (int k = 0; k < out.occluder_count; ++k) {
    ObservedOccluder& o = out.occluders[k];
    const Eigen::Vector3d shift = bMc_then.linear().transpose() * (o.velocity * horizon);
    for (int i = 0; i < o.count; ++i)
      move(o.vertices[i], shift);
    for (int i = 0; i < o.solid.count; ++i)  // the whole solid, in front of the camera or not
      o.solid.points_c[i] = thenMnow * o.solid.points_c[i] + shift;
  }
  return out;
}

}  // namespace clearview
