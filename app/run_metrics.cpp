#include "app/run_metrics.h"

#include "core/stall.h"

#include <algorithm>
#include <cmath>

namespace clearview::app {

void StallMeter::add(double t, double dt, bool enabled, const Eigen::Vector3d& command,
                     const Eigen::Vector3d& tcp, bool excused) {
  if (excused) {
    stalled_ = false;  // neither counted nor ending the stall
    return;
  }
  stalled_ = enabled && operatorStalled(command, tcp);
  if (!stalled_) {
    current_ = 0;
    return;
  }
  if (current_ == 0) current_start_ = t;
  current_ += dt;
  total_ += dt;
  if (current_ > longest_) {
    longest_ = current_;
    longest_start_ = current_start_;
  }
}

void DwellMeter::add(int state, double dt) {
  if (state < 0 || state >= static_cast<int>(longest_.size())) return;
  current_ = state == last_ ? current_ + dt : dt;
  last_ = state;
  double& l = longest_[static_cast<size_t>(state)];
  l = std::max(l, current_);
}

HighPassRms::HighPassRms(double cutoff_hz, double sample_hz) : settle_(static_cast<long>(sample_hz)) {
  // Bilinear transform of H(s) = s^2 / (s^2 + sqrt(2) w s + w^2), with the cut-off pre-warped.
  const double k = std::tan(M_PI * cutoff_hz / sample_hz), q = std::sqrt(2.0);
  const double norm = 1.0 / (1.0 + q * k + k * k);
  b0_ = norm;
  b1_ = -2.0 * norm;
  b2_ = norm;
  a1_ = 2.0 * (k * k - 1.0) * norm;
  a2_ = (1.0 - q * k + k * k) * norm;
}

void HighPassRms::add(const Eigen::Vector3d& x) {
  const Eigen::Vector3d y = b0_ * x + b1_ * x1_ + b2_ * x2_ - a1_ * y1_ - a2_ * y2_;
  x2_ = x1_;
  x1_ = x;
  y2_ = y1_;
  y1_ = y;
  if (++n_ <= settle_) return;
  sum_sq_ += y.squaredNorm();
  ++counted_;
}

double HighPassRms::rms() const {
  return counted_ ? std::sqrt(sum_sq_ / static_cast<double>(counted_)) : 0.0;
}

}  // namespace clearview::app
