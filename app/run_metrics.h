#pragma once
/// \file run_metrics.h
/// The liveness figures of a run (issue 28): how long the operator was left waiting (stalls), the longest
/// stay in each FSM state, and the ripple of the tool's velocity. Plain accumulators fed once per tick by
/// RunRecorder; none allocates after construction.

#include <Eigen/Core>

#include <array>

namespace clearview::app {

/// A stall: operatorStalled() (core/stall.h) with the command enabled. The longest unbroken stall is the
/// figure; ticks on which the controller holds the tool off a surface (sliding, or no way round: the view
/// announces those) neither count nor end a stall.
class StallMeter {
 public:
  /// One tick of `dt` seconds: the commanded and the measured TCP velocity (one frame, m/s).
  void add(double t, double dt, bool enabled, const Eigen::Vector3d& command, const Eigen::Vector3d& tcp,
           bool excused);
  double longest() const { return longest_; }             ///< s
  double longestStart() const { return longest_start_; }  ///< s, when the longest stall began (-1: none)
  double total() const { return total_; }                 ///< s, all stalled ticks
  /// Is the tick just added part of a stall?
  bool stalled() const { return stalled_; }

 private:
  double current_ = 0, current_start_ = -1, longest_ = 0, longest_start_ = -1, total_ = 0;
  bool stalled_ = false;
};

/// The longest unbroken stay in each of the FSM's states, indexed by FsmStateId's value.
class DwellMeter {
 public:
  void add(int state, double dt);
  double longest(int state) const { return longest_[static_cast<size_t>(state)]; }
  int last() const { return last_; }  ///< the state of the last tick (-1: none)

 private:
  std::array<double, 4> longest_{};
  double current_ = 0;
  int last_ = -1;
};

/// RMS of a 3-vector signal's part above a cut-off frequency: each component through a second-order
/// Butterworth high-pass (bilinear transform; a biquad is four lines and no library of ours has one),
/// the first second after the start skipped while the filter settles.
class HighPassRms {
 public:
  HighPassRms(double cutoff_hz, double sample_hz);
  void add(const Eigen::Vector3d& x);
  double rms() const;  ///< of the filtered vector's norm; 0 before the filter settled

 private:
  double b0_, b1_, b2_, a1_, a2_;
  Eigen::Vector3d x1_ = Eigen::Vector3d::Zero(), x2_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d y1_ = Eigen::Vector3d::Zero(), y2_ = Eigen::Vector3d::Zero();
  long n_ = 0, settle_;
  double sum_sq_ = 0;
  long counted_ = 0;
};

}  // namespace clearview::app
