#include "app/run_recorder.h"

#include "app/output_files.h"
#include "robots/dual_arm_model.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

namespace clearview::app {

namespace fs = std::filesystem;

RunRecorder::RunRecorder(const Scenario& sc, const std::string& out_dir, bool files, long ticks,
                         SimSummary& summary)
    : sc_(sc), sum_(summary), files_(files), ticks_(ticks) {
  log_file_ = (fs::path(out_dir) / "log.csv").string();
  if (files_) {
    log_.open(log_file_);
    if (!log_) throw std::runtime_error(log_file_ + ": cannot write the log");
  }
  log_ << "t,state";
  for (const char* arm : {"cam", "tool"})
    for (int i = 1; i <= kArmDof; ++i)
      log_ << ",q_" << arm << i;
  for (const char* arm : {"cam", "tool"})
    for (int i = 1; i <= kArmDof; ++i)
      log_ << ",qd_" << arm << i;
  log_ << ",tool_u,tool_v,goal_u,goal_v,goal_area,occluder_u,occluder_v,occluder_area,master_vx,master_vy,"
          "master_vz,tcp_vx,tcp_vy,tcp_vz,fov_margin,occlusion_margin,true_occlusion_margin,path_clearance,"
          "occluded,solve_us,build_us,qp_rows,solver_status,fallback,holding\n";
  log_header_bytes_ = files_ ? static_cast<long>(log_.tellp()) : 0;
  solve_times_.reserve(static_cast<size_t>(std::max(0L, ticks)));
}

void RunRecorder::tick(const DualArmModel& model, const TickRecord& r) {
  const double t = r.t;
  const ControlOutput& out = *r.out;
  if (sum_.states.empty() || sum_.states.back() != letter(out.state))
    sum_.states.push_back(letter(out.state));

  // Ground truth.
  const Eigen::Vector3d cam = model.bMc().translation(), tcp = model.bMtcp(ArmRole::tool).translation(),
                        goal_top = sc_.goal.topCentreAt(t);
  const bool occluded = sc_.occluder.blocks(cam, tcp, t) || sc_.occluder.blocks(cam, goal_top, t);
  if (occluded) ++sum_.occluded_ticks;
  auto inView = [&](const Eigen::Vector3d& bP) {
    const CameraIntrinsics::Projection p = sc_.camera.project(model.bMc().inverse() * bP, 0.0);
    return p.in_front && sc_.camera.contains(p.uv);
  };
  bool out_of_view = !inView(tcp);
  for (const auto& g : sc_.goal.topFaceAt(t))
    out_of_view = out_of_view || !inView(g);
  if (out_of_view) ++sum_.fov_exit_ticks;
  if (!out_of_view) all_in_view_once_ = true;
  if (out_of_view && !all_in_view_once_) ++sum_.fov_exit_ticks_start;
  const auto corners = sc_.occluder.verticesAt(t);
  truth_.update(model, sc_.camera, corners.data(), static_cast<int>(corners.size()));
  double true_margin = INFINITY;
  for (const Eigen::Vector3d& p : {tcp, goal_top}) {
    const CameraIntrinsics::Projection c = sc_.camera.project(model.bMc().inverse() * p, truth_.minDepth());
    if (!c.in_front || truth_.hullSize() < 3) continue;
    double sd;
    truth_.contains(c.uv, &sd);
    true_margin = std::min(true_margin, sd);
  }
  sum_.min_occlusion_margin_px = std::min(sum_.min_occlusion_margin_px, true_margin);
  if (!sum_.goal_reached && (tcp - goal_top).norm() <= sc_.goal_tolerance) {
    sum_.goal_reached = true;
    sum_.time_to_goal_s = t;
  }

  // The controller's figures.
  tcp_c_ = model.bMc().linear().transpose() * model.tcpVelocity(ArmRole::tool).head<3>();
  if (r.command->enabled) {
    tracking_sq_ += (tcp_c_ - r.command->velocity_c).squaredNorm();
    ++tracking_n_;
  }
  if (out.qp.fallback != QpFallback::none) {
    ++sum_.qp_failures;
    ++sum_.qp_failures_by_cause[r.failure_cause];
  }
  if (out.holding) ++sum_.hold_ticks;
  if (r.observation->goal_lost) ++sum_.goal_lost_ticks;
  if (r.observation->occluder_lost) ++sum_.occluder_lost_ticks;
  solve_times_.push_back(out.qp.solve_us);
  sum_.inside_events = out.inside_events;

  // Logged as is, even behind the camera (the column says where the projection falls).
  const Eigen::Vector3d ct = model.bMc().inverse() * tcp;
  tool_uv_ = sc_.camera.toPixel({ct.x() / ct.z(), ct.y() / ct.z()});
  if (r.k % sc_.log_decimation == 0) logRow(r, occluded, true_margin);
}

void RunRecorder::logRow(const TickRecord& r, bool occluded, double true_margin) {
  const ControlOutput& out = *r.out;
  const MasterCommand& command = *r.command;
  char line[512];
  std::snprintf(line, sizeof line, "%.4f,%s", r.t, letter(out.state));
  log_ << line;
  for (int i = 0; i < kDof; ++i)
    log_ << ',' << r.robot->q[i];
  for (int i = 0; i < kDof; ++i)
    log_ << ',' << r.robot->qd[i];
  Eigen::Vector2d goal_uv(NAN, NAN), occ_uv(NAN, NAN);
  double goal_area = NAN, occ_area = NAN;
  if (const ServoContext* c = r.qp_context) {
    if (c->goal_seen) {
      goal_uv = c->goal_centroid.value;
      goal_area = c->goal_area.value[0];
    }
    if (c->occluder_seen) {
      occ_uv = c->occluder.centroid().value;
      occ_area = c->occluder.area().value[0];
    }
  }
  std::snprintf(
      line, sizeof line,
      ",%.3f,%.3f,%.3f,%.3f,%.1f,%.3f,%.3f,%.1f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.3f,%.3f,%.3f,%.3f,%d,%"
      ".2f,%.2f,%d,%s,%s,%d\n",
      tool_uv_.x(), tool_uv_.y(), goal_uv.x(), goal_uv.y(), goal_area, occ_uv.x(), occ_uv.y(), occ_area,
      command.velocity_c.x(), command.velocity_c.y(), command.velocity_c.z(), tcp_c_.x(), tcp_c_.y(),
      tcp_c_.z(), std::isfinite(out.fov_margin) ? out.fov_margin : -1.0,
      std::isfinite(out.occlusion_margin) ? out.occlusion_margin : -1.0,
      std::isfinite(true_margin) ? true_margin : -1.0,
      std::isfinite(out.path_clearance) ? out.path_clearance : NAN, occluded ? 1 : 0, out.qp.solve_us,
      out.build_us, out.qp_rows, toString(out.qp.status), toString(out.qp.fallback), out.holding ? 1 : 0);
  log_ << line;
  if (r.k == 0 && files_) {
    const std::string warning = logSizeWarning(log_file_, static_cast<long>(log_.tellp()) - log_header_bytes_,
                                               ticks_ / sc_.log_decimation, sc_.log_decimation);
    if (!warning.empty()) std::fprintf(stderr, "\nclearview: %s\n", warning.c_str());
  }
}

void RunRecorder::finish() {
  if (files_) {
    log_.close();
    if (!log_) throw std::runtime_error(log_file_ + ": the log could not be written in full");
  }
  sum_.master_tracking_rms = tracking_n_ ? std::sqrt(tracking_sq_ / tracking_n_) : 0.0;
  sum_.solve_p50_us = percentile(solve_times_, 0.5);
  sum_.solve_p99_us = percentile(solve_times_, 0.99);
  sum_.solve_max_us = solve_times_.empty() ? 0 : *std::max_element(solve_times_.begin(), solve_times_.end());
}

}  // namespace clearview::app
