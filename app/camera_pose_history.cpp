#include "app/camera_pose_history.h"

#include <algorithm>
#include <stdexcept>

namespace clearview::app {

CameraPoseHistory::CameraPoseHistory(int capacity) : ring_(static_cast<size_t>(std::max(capacity, 2))) {}

void CameraPoseHistory::push(double t, const Eigen::Isometry3d& bMc) {
  if (count_ > 0 && !(t > nth(count_ - 1).t))
    throw std::logic_error("CameraPoseHistory: poses must come in time order");
  Stamped& slot = ring_[static_cast<size_t>((first_ + count_) % capacity())];
  slot.t = t;
  slot.bMc = bMc;
  if (count_ < capacity())
    ++count_;
  else
    first_ = (first_ + 1) % capacity();
}

Eigen::Isometry3d CameraPoseHistory::at(double t) const {
  if (count_ == 0) return Eigen::Isometry3d::Identity();
  if (t <= nth(0).t) return nth(0).bMc;
  if (t >= nth(count_ - 1).t) return nth(count_ - 1).bMc;
  // The first pose at or after t (binary search over the ring's logical order).
  int lo = 0, hi = count_ - 1;
  while (lo < hi) {
    const int mid = (lo + hi) / 2;
    if (nth(mid).t < t)
      lo = mid + 1;
    else
      hi = mid;
  }
  const Stamped& b = nth(lo);
  if (b.t - t <= 1e-9) return b.bMc;
  const Stamped& a = nth(lo - 1);
  if (t - a.t <= 1e-9) return a.bMc;
  const double w = (t - a.t) / (b.t - a.t);
  const Eigen::Quaterniond qa(a.bMc.linear()), qb(b.bMc.linear());
  Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
  m.linear() = qa.slerp(w, qb).toRotationMatrix();
  m.translation() = (1 - w) * a.bMc.translation() + w * b.bMc.translation();
  return m;
}

}  // namespace clearview::app
