#include "app/run_log.h"

#include "app/sim_runner.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace clearview::app {
namespace {

void appendf(std::string& row, const char* format, double value) {
  char text[64];
  std::snprintf(text, sizeof text, format, value);
  row += ',';
  row += text;
}

/// +inf ("nothing to protect") as `infinite` in the log.
double finiteOr(double value, double infinite) {
  return std::isfinite(value) ? value : infinite;
}

std::vector<LogColumn> makeColumns() {
  std::vector<LogColumn> c;
  auto number = [&c](std::string name, const char* format, std::function<double(const OutputTick&)> get) {
    c.push_back({std::move(name),
                 [format, get](const OutputTick& k, std::string& row) { appendf(row, format, get(k)); }});
  };
  auto text = [&c](std::string name, std::function<const char*(const OutputTick&)> get) {
    c.push_back({std::move(name), [get](const OutputTick& k, std::string& row) {
                   row += ',';
                   row += get(k);
                 }});
  };
  using T = const OutputTick&;
  number("t", "%.4f", [](T k) { return k.t; });  // s
  text("state", [](T k) { return letter(k.out.state); });
  // Joint positions (rad) and velocities (rad/s), camera arm then tool arm, axes 1..7.
  for (const char* quantity : {"q", "qd"})
    for (int arm = 0; arm < 2; ++arm)
      for (int i = 0; i < kArmDof; ++i) {
        const bool velocity = quantity[1] == 'd';
        const int j = arm * kArmDof + i;
        number(std::string(quantity) + (arm == 0 ? "_cam" : "_tool") + std::to_string(i + 1), "%g",
               [velocity, j](T k) { return velocity ? k.qd[j] : k.q[j]; });
      }
  // The true TCP in the image, px, and the measured features (NaN while not seen).
  number("tool_u", "%.3f", [](T k) { return k.tool_uv.x(); });
  number("tool_v", "%.3f", [](T k) { return k.tool_uv.y(); });
  number("goal_u", "%.3f", [](T k) { return k.out.features.goal_centroid.x(); });
  number("goal_v", "%.3f", [](T k) { return k.out.features.goal_centroid.y(); });
  number("goal_area", "%.1f", [](T k) { return k.out.features.goal_area; });  // px^2
  number("occluder_u", "%.3f", [](T k) { return k.out.features.occluder_centroid.x(); });
  number("occluder_v", "%.3f", [](T k) { return k.out.features.occluder_centroid.y(); });
  number("occluder_area", "%.1f", [](T k) { return k.out.features.occluder_area; });
  // The camera's roll and the roll task's reference, and the optical axis's angle from the vertical, rad.
  number("camera_roll", "%.4f", [](T k) { return k.out.features.roll; });
  number("roll_reference", "%.4f", [](T k) { return k.out.features.roll_reference; });
  number("axis_from_vertical", "%.4f", [](T k) { return k.out.features.axis_from_vertical; });
  // Which occluder those are (0 [occluder], 1 [occluder2], ...; 8.. the tool arm's links): S_O's.
  number("occluder_id", "%g", [](T k) { return k.out.features.occluder; });
  // The operator's velocity command and the TCP's velocity, camera frame, m/s.
  for (int i = 0; i < 3; ++i) {
    const std::string axis(1, "xyz"[i]);
    number("master_v" + axis, "%.5f", [i](T k) { return k.master_velocity_c[i]; });
  }
  for (int i = 0; i < 3; ++i) {
    const std::string axis(1, "xyz"[i]);
    number("tcp_v" + axis, "%.5f", [i](T k) { return k.tcp_velocity_c[i]; });
  }
  // Where the TCP and the camera are, base frame, m.
  for (int i = 0; i < 3; ++i)
    number(std::string("tcp_") + "xyz"[i], "%.4f", [i](T k) { return k.tcp_b[i]; });
  for (int i = 0; i < 3; ++i)
    number(std::string("camera_") + "xyz"[i], "%.4f", [i](T k) { return k.camera_b[i]; });
  // Margins, px: -1 when nothing is protected (the path's clearance: NaN).
  number("fov_margin", "%.3f", [](T k) { return finiteOr(k.out.fov_margin, -1.0); });
  number("occlusion_margin", "%.3f", [](T k) { return finiteOr(k.out.occlusion_margin, -1.0); });
  number("true_occlusion_margin", "%.3f", [](T k) { return finiteOr(k.true_margin, -1.0); });
  number("path_clearance", "%.3f", [](T k) { return finiteOr(k.out.path_clearance, NAN); });
  number("occluded", "%.0f", [](T k) { return k.occluded ? 1.0 : 0.0; });  // ground truth
  // The QP: solve and build times (us), rows, the solver's status and the fallback taken.
  number("solve_us", "%.2f", [](T k) { return k.out.qp.solve_us; });
  number("build_us", "%.2f", [](T k) { return k.out.build_us; });
  number("qp_rows", "%.0f", [](T k) { return static_cast<double>(k.out.qp_rows); });
  text("solver_status", [](T k) { return toString(k.out.qp.status); });
  text("fallback", [](T k) { return toString(k.out.qp.fallback); });
  number("holding", "%.0f", [](T k) { return k.out.holding ? 1.0 : 0.0; });  // the camera held
  // 3D safety (docs/collision.md): the collision rows, the smallest distances the controller measured (m,
  // -1 beyond its influence distance), the tool held off a surface (sliding: the operator is told), and the
  // ground truth's smallest distance of any link to an object or the table and its penetration flag.
  number("collision_rows", "%.0f", [](T k) { return static_cast<double>(k.out.collision_rows); });
  number("min_arm_distance", "%.4f", [](T k) { return finiteOr(k.out.min_arm_distance, -1.0); });
  number("min_object_distance", "%.4f", [](T k) { return finiteOr(k.out.min_object_distance, -1.0); });
  number("sliding", "%.0f", [](T k) { return k.out.sliding ? 1.0 : 0.0; });
  // The slide's turn of the push (m/s along the way round, the object gone around: -1 none) and no way round.
  number("slide_speed", "%.4f", [](T k) { return k.out.slide_speed; });
  number("slide_object", "%.0f", [](T k) { return static_cast<double>(k.out.slide_object); });
  number("no_way_round", "%.0f", [](T k) { return k.out.no_way_round ? 1.0 : 0.0; });
  number("true_min_distance", "%.4f", [](T k) { return finiteOr(k.true_min_distance, -1.0); });
  number("collision", "%.0f", [](T k) { return k.collision ? 1.0 : 0.0; });
  // Liveness (docs/fsm.md): the operator commands at least 1 cm/s and the tool moves at under a quarter.
  number("stalled", "%.0f", [](T k) { return k.stalled ? 1.0 : 0.0; });
  number("operator_release", "%.3f", [](T k) { return k.out.operator_release; });
  number("occlusion_yield", "%.0f", [](T k) { return k.out.occlusion_yield ? 1.0 : 0.0; });
  return c;
}

}  // namespace

const std::vector<LogColumn>& logColumns() {
  static const std::vector<LogColumn> columns = makeColumns();
  return columns;
}

RunLog::RunLog(const std::string& file, long rows, int decimation)
    : file_(file), rows_(rows), decimation_(decimation) {
  if (file_.empty()) return;
  out_.open(file_);
  if (!out_) throw std::runtime_error(file_ + ": cannot write the log");
  std::string header;
  for (const LogColumn& column : logColumns())
    header += (header.empty() ? "" : ",") + column.name;
  out_ << header << '\n';
  row_.reserve(1024);
}

void RunLog::write(const OutputTick& tick) {
  if (file_.empty()) return;
  row_.clear();
  for (const LogColumn& column : logColumns())
    column.write(tick, row_);
  // Every column writes its separator first: the row starts after the first one.
  out_.write(row_.data() + 1, static_cast<std::streamsize>(row_.size() - 1));
  out_.put('\n');
  if (first_) {
    first_ = false;
    const std::string warning =
        logSizeWarning(file_, static_cast<long>(row_.size()), rows_ / decimation_, decimation_);
    if (!warning.empty()) std::fprintf(stderr, "\nclearview: %s\n", warning.c_str());
  }
}

void RunLog::close() {
  if (file_.empty()) return;
  out_.close();
  if (!out_) throw std::runtime_error(file_ + ": the log could not be written in full");
}

}  // namespace clearview::app
