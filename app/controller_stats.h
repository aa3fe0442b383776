#pragma once
/// \file controller_stats.h
/// The controller's and the operator's figures of a run (ControlFigures): the states visited, the
/// operator's stalls, the stays in each state, the velocity's ripple, the tracking error, the QP's
/// failures and solve times. From the ticks alone (the controller's output, the command, the TCP's
/// velocity), and the referee's truth where it is there (the goal reached, the tool held at d_s), so a
/// real robot's run has them too.

#include "app/run_metrics.h"
#include "app/run_observer.h"
#include "app/run_summary.h"

#include <vector>

namespace clearview::app {

class ControllerStats final : public RunObserver {
 public:
  /// `rate_hz`: the control rate; `security`: d_s (m), the distance at which a tool held off a surface is
  /// excused from the stalls; `ticks`: the run's length (the solve times' storage is made once).
  ControllerStats(double rate_hz, double security, long ticks);

  /// Reads the tick after the referee has filled in its truth (OutputTick::goal_reached,
  /// ::true_tool_distance) and the loop its TCP's velocity; sets OutputTick::stalled.
  void tick(OutputTick& row) override;
  /// The figures, complete once the outputs have stopped.
  ControlFigures figures() const;

 private:
  double dt_, security_;
  ControlFigures fig_;  ///< the counters; figures() adds what is computed at the end
  double tracking_sq_ = 0;
  long tracking_n_ = 0;
  std::vector<double> solve_times_;
  StallMeter stalls_;  ///< until the goal is reached
  DwellMeter dwell_;
  HighPassRms tool_ripple_, master_ripple_;
};

}  // namespace clearview::app
