#include "teleop/scripted_master.h"

#include <algorithm>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace clearview {

ScriptedMaster::ScriptedMaster(const Config& config, const MasterMapping::Config& mapping)
    : config_(config), mapping_(mapping) {
  if (!(config.speed > 0)) throw std::invalid_argument("scripted operator: speed must be positive");
}

MasterReading ScriptedMaster::read(double t, const SlaveView& slave) {
  MasterReading r;
  r.enabled = true;
  if (t < config_.start_time) return r;
  auto advance = [&] {
    ++next_;
    best_distance_ = INFINITY;
    progress_time_ = t;
    held_near_since_ = INFINITY;
  };
  while (next_ < config_.waypoints.size() &&
         (config_.waypoints[next_] - slave.b_tcp).norm() < config_.reach_tolerance)
    advance();
  // Held near the waypoint: timed from the first tick held there, until the TCP leaves its neighbourhood
  // (the hold itself may lapse for a tick as the slide's way is taken and dropped).
  if (next_ + 1 < config_.waypoints.size() &&
      (config_.waypoints[next_] - slave.b_tcp).norm() < config_.held_reach) {
    if (held_) held_near_since_ = std::min(held_near_since_, t);
    if (held_ && t - held_near_since_ >= config_.held_time) advance();
  } else {
    held_near_since_ = INFINITY;
  }
  if (next_ == config_.waypoints.size()) return r;  // done: handle centred
  double dist = (config_.waypoints[next_] - slave.b_tcp).norm();
  if (dist < best_distance_ - config_.give_up_progress || !std::isfinite(best_distance_)) {
    best_distance_ = dist;
    progress_time_ = t;
  } else if (next_ + 1 < config_.waypoints.size() && t - progress_time_ > config_.give_up_time) {
    advance();
    dist = (config_.waypoints[next_] - slave.b_tcp).norm();
    best_distance_ = dist;
  }
  const Eigen::Vector3d to = config_.waypoints[next_] - slave.b_tcp;
  const double speed = config_.speed * std::min(1.0, dist / config_.slow_radius);
  const Eigen::Vector3d v_c = slave.bRc.transpose() * (to / dist * speed);
  // The handle displacement that the mapping turns into v_c (its deadband added back).
  const Eigen::Vector3d m = mapping_.cRm.transpose() * v_c / mapping_.gain;
  const double n = m.norm();
  r.position = n > 0 ? Eigen::Vector3d(m * ((n + mapping_.deadband) / n)) : m;
  return r;
}

CsvReplayMaster::CsvReplayMaster(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file + ": cannot open the master recording");
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (number == 1 || line.empty() || line[0] == '#') continue;  // header
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream s(line);
    Sample sample{0, Eigen::Vector3d::Zero(), true};
    int enabled = 1;
    if (!(s >> sample.t >> sample.x.x() >> sample.x.y() >> sample.x.z()))
      throw std::runtime_error(file + ":" + std::to_string(number) + ": expected t,x,y,z[,enabled], got '" +
                               line + "'");
    if (s >> enabled) sample.enabled = enabled != 0;
    if (!samples_.empty() && sample.t <= samples_.back().t)
      throw std::runtime_error(file + ":" + std::to_string(number) + ": time " + std::to_string(sample.t) +
                               " does not increase");
    samples_.push_back(sample);
  }
  if (samples_.empty()) throw std::runtime_error(file + ": no samples");
}

MasterReading CsvReplayMaster::read(double t, const SlaveView&) {
  MasterReading r;
  if (t <= samples_.front().t) {
    r.position = samples_.front().x;
    r.enabled = samples_.front().enabled;
    return r;
  }
  if (t >= samples_.back().t) return r;  // recording over: let go
  const auto it = std::upper_bound(samples_.begin(), samples_.end(), t,
                                   [](double v, const Sample& s) { return v < s.t; });
  const Sample& b = *it;
  const Sample& a = *(it - 1);
  const double w = (t - a.t) / (b.t - a.t);
  r.position = (1 - w) * a.x + w * b.x;
  r.enabled = a.enabled;
  return r;
}

}  // namespace clearview
