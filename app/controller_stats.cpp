#include "app/controller_stats.h"

#include "app/output_tick.h"
#include "core/statistics.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <string_view>

namespace clearview::app {
namespace {

/// Hz: the velocity ripple is the part above this (the operator's own motion lies below it).
constexpr double kRippleCutoffHz = 2.0;

/// A tool arm this near d_s from a surface (m) is held there (the stalls excuse it).
constexpr double kHeldTolerance = 0.001;

/// Adds one tick to each row of a "; "-separated Controller::failureRows() list ("+N more" counts N ticks
/// under "more rows": the row names past the first 12 are not known).
void countRelaxedRows(const char* rows, std::map<std::string, long>& counts) {
  std::string_view list(rows);
  while (!list.empty()) {
    const size_t end = list.find("; ");
    const std::string_view item = list.substr(0, end);
    if (!item.empty() && item.front() == '+')
      counts["more rows"] += std::atol(std::string(item.substr(1)).c_str());
    else if (!item.empty())
      ++counts[std::string(item)];
    list = end == std::string_view::npos ? std::string_view() : list.substr(end + 2);
  }
}

}  // namespace

ControllerStats::ControllerStats(double rate_hz, double security, long ticks)
    : dt_(1.0 / rate_hz),
      security_(security),
      tool_ripple_(kRippleCutoffHz, rate_hz),
      master_ripple_(kRippleCutoffHz, rate_hz) {
  solve_times_.reserve(static_cast<size_t>(std::max(0L, ticks)));
}

void ControllerStats::tick(OutputTick& row) {
  const ControlOutput& out = row.out;
  const Eigen::Vector3d& tcp_c = row.tcp_velocity_c;
  if (fig_.states.empty() || fig_.states.back() != letter(out.state))
    fig_.states.push_back(letter(out.state));
  if (out.occlusion_yield) ++fig_.occlusion_yields;
  if (row.command_enabled) {
    tracking_sq_ += (tcp_c - row.master_velocity_c).squaredNorm();
    ++tracking_n_;
  }
  // Stalls are counted until the goal is reached (the job is done then). Held off a surface excuses a
  // tick: a tool contact row active (ControlOutput::sliding), no way round, or the tool arm at d_s from a
  // box or the table (truth, within 1 mm: the row's activity flickers at rest there, docs/decisions.md,
  // "A tool held at d_s excuses a stall").
  const bool held = out.sliding || out.no_way_round || row.true_tool_distance <= security_ + kHeldTolerance;
  if (!row.goal_reached) stalls_.add(row.t, dt_, row.command_enabled, row.master_velocity_c, tcp_c, held);
  row.stalled = !row.goal_reached && stalls_.stalled();
  dwell_.add(static_cast<int>(out.state), dt_);
  tool_ripple_.add(tcp_c);
  master_ripple_.add(row.command_enabled ? row.master_velocity_c : Eigen::Vector3d::Zero());
  if (out.qp.fallback != QpFallback::none) {
    ++fig_.qp_failures;
    ++fig_.qp_failures_by_cause[row.failure_cause];
    countRelaxedRows(row.failure_rows, fig_.qp_relaxed_rows);
  }
  if (out.holding) ++fig_.hold_ticks;
  solve_times_.push_back(out.qp.solve_us);
  fig_.inside_events = out.inside_events;
}

ControlFigures ControllerStats::figures() const {
  ControlFigures f = fig_;
  f.longest_stall_s = stalls_.longest();
  f.longest_stall_start_s = stalls_.longestStart();
  f.stall_time_s = stalls_.total();
  for (FsmStateId id :
       {FsmStateId::setup, FsmStateId::approach, FsmStateId::conclusion, FsmStateId::occlusion})
    f.time_in_state_s[letter(id)] = dwell_.longest(static_cast<int>(id));
  if (dwell_.last() >= 0) f.final_state = letter(static_cast<FsmStateId>(dwell_.last()));
  f.tool_velocity_ripple = tool_ripple_.rms();
  f.master_velocity_ripple = master_ripple_.rms();
  f.master_tracking_rms = tracking_n_ ? std::sqrt(tracking_sq_ / tracking_n_) : 0.0;
  f.solve_p50_us = quantile(solve_times_, 0.5);
  f.solve_p99_us = quantile(solve_times_, 0.99);
  f.solve_max_us = solve_times_.empty() ? 0 : *std::max_element(solve_times_.begin(), solve_times_.end());
  return f;
}

}  // namespace clearview::app
