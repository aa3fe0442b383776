#include "teleop/falcon_master.h"

#include "teleop/falcon_kinematics.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <stdexcept>

namespace clearview {

using namespace falcon;
using Clock = std::chrono::steady_clock;

namespace {

/// Device frame -> the reading's (camera) axes and back: x kept, y and z flipped (an involution).
Eigen::Vector3d toReadingAxes(const Eigen::Vector3d& v) {
  return {v.x(), -v.y(), -v.z()};
}

/// libnifalcon's motor scale (command = -10000 tau, tau in N m), capped: the int16 wraps near 100 N, and the
/// force limit keeps commands far below this cap.
constexpr double kTorqueScale = -10000.0;
constexpr double kMaxMotorCommand = 4096.0;
constexpr int kLoadAttempts = 3;

void printLoadProgress(size_t sent, size_t total) {
  std::fprintf(stderr, "\rfalcon: firmware %3zu%%", 100 * sent / total);
  if (sent == total) std::fprintf(stderr, "\n");
}

/// A late packet or two (a busy host) keeps the last buttons: the force does not drop and come back.
constexpr int kHoldButtonsCycles = 20;

}  // namespace

Eigen::Vector3d FalconHaptics::cue(const Eigen::Vector3d& e) const {
  const double n = e.norm();
  if (!(n > cue_deadband)) return Eigen::Vector3d::Zero();
  return -cue_gain * (n - cue_deadband) / n * e;
}

Eigen::Vector3d FalconHaptics::force(const Eigen::Vector3d& offset, const Eigen::Vector3d& cue_error,
                                     bool engaged, const Eigen::Vector3d& last, double dt) const {
  if (!engaged) return Eigen::Vector3d::Zero();  // released or faulted: at once, not ramped
  Eigen::Vector3d f = -spring * offset + cue(cue_error);
  const double n = f.norm();
  if (n > max_force) f *= max_force / n;
  const Eigen::Vector3d step = f - last;
  const double max_step = max_force_rate * dt;
  if (step.norm() > max_step) f = last + step * (max_step / step.norm());
  return f;
}

FalconMaster::FalconMaster(std::unique_ptr<FtdiTransport> transport, const std::vector<uint8_t>& firmware,
                           const Config& config)
    : transport_(std::move(transport)), config_(config) {
  if (!(config.io_rate_hz > 0) || config.watchdog_cycles < 1)
    throw std::invalid_argument("falcon: the I/O rate and the watchdog must be positive");
  description_ = "falcon (" + transport_->describe() + ")";
  setNormalMode(*transport_);
  if (!firmwareRunning(*transport_, 100)) {
    if (firmware.empty())
      throw std::invalid_argument(
          "falcon: the Falcon's firmware is not running and no firmware was given: set falcon.firmware "
          "(--falcon.firmware FILE) to your copy of Novint's firmware (README: Novint Falcon)");
    // Loads often need a second try on real devices (libnifalcon's users report it): kLoadAttempts, each
    // from the DTR pulse on.
    for (int attempt = 1;; ++attempt) {
      std::fprintf(stderr, "falcon: loading the firmware (%zu bytes, attempt %d of %d)\n", firmware.size(),
                   attempt, kLoadAttempts);
      try {
        loadFirmware(*transport_, firmware, 20, printLoadProgress);
        if (!firmwareRunning(*transport_, 1000))
          throw FalconError(
              "falcon: the firmware was loaded and echoed, but the device does not answer I/O packets");
        break;
      } catch (const FalconError& e) {
        std::fprintf(stderr, "\n");
        if (attempt == kLoadAttempts) throw;
        std::fprintf(stderr, "%s; trying again\n", e.what());
      }
    }
    status_.firmware_loaded = true;
  }
  thread_ = std::thread(&FalconMaster::run, this);
}

FalconMaster::~FalconMaster() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

std::string FalconMaster::name() const {
  return description_;
}

void FalconMaster::stop(const std::string& why) {
  if (fault_.empty()) fault_ = why;
  status_.force.setZero();
}

void FalconMaster::run() {
  const auto period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / config_.io_rate_hz));
  const double dt = 1.0 / config_.io_rate_hz;
  PacketParser<DevicePacket> parser;
  Eigen::Vector3d position = config_.centre, force = Eigen::Vector3d::Zero();
  bool homed = false, engaged = false, position_known = false;
  int missed = 0;
  uint8_t buttons = 0;
  bool told_to_home = false;
  Clock::time_point next = Clock::now();
  uint8_t packet[kPacketSize], in[4 * kPacketSize];
  try {
    while (!stop_) {
      // The force for this cycle, from the last position, as torques J^T F.
      HapticCue cue;
      Clock::time_point cue_time;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        cue = cue_;
        cue_time = cue_time_;
      }
      const bool cue_fresh =
          std::chrono::duration<double>(Clock::now() - cue_time).count() < config_.cue_timeout_s;
      const Eigen::Vector3d cue_error =
          cue_fresh ? toReadingAxes(cue.velocity_error) : Eigen::Vector3d::Zero();
      force =
          config_.haptics.force(position - config_.centre, cue_error, engaged && position_known, force, dt);
      HostPacket host;
      Eigen::Vector3d theta;
      Eigen::Matrix3d J;
      if (!force.isZero() && FalconKinematics::inverse(position, theta) &&
          FalconKinematics::jacobian(position, theta, J)) {
        const Eigen::Vector3d tau = J.transpose() * force;
        for (int m = 0; m < 3; ++m)
          host.motor[m] =
              static_cast<int16_t>(std::clamp(kTorqueScale * tau[m], -kMaxMotorCommand, kMaxMotorCommand));
      } else {
        force.setZero();
      }
      // Red while the operator is held back: a cue acts, or the controller says it holds the tool.
      const bool cueing = !config_.haptics.cue(cue_error).isZero() && engaged;
      const bool held = cueing || (cue_fresh && cue.held && engaged);
      host.flags = kHomingMode | (!homed ? kLedBlue : held ? kLedRed : kLedGreen);
      encode(host, packet);
      transport_->write(packet, sizeof packet);

      // The answer: one packet, possibly in pieces, within about a cycle.
      bool fresh = false;
      const Clock::time_point deadline = Clock::now() + period + std::chrono::milliseconds(2);
      do {
        const size_t n = readSerial(*transport_, in, sizeof in, 1);
        fresh = parser.feed(in, n) > 0 || fresh;
      } while (!fresh && Clock::now() < deadline);
      if (fresh) {
        missed = 0;
        const DevicePacket& d = parser.latest();
        homed = d.homed == kAllHomed;
        buttons = d.buttons;
        for (int m = 0; m < 3; ++m)
          theta[m] = FalconKinematics::encoderToAngle(d.encoder[m]);
        Eigen::Vector3d p;
        position_known = FalconKinematics::forward(theta, position, p) && homed;
        if (position_known) position = p;
        if (!homed && !told_to_home) {
          std::fprintf(stderr,
                       "falcon: homing: pull the grip all the way out, then push it all the way in\n");
          told_to_home = true;
        }
      } else if (++missed > kHoldButtonsCycles) {
        buttons = 0;  // released until the device answers again
      }
      if (missed >= config_.watchdog_cycles) {
        throw FalconError("falcon: no valid packet from the device in " + std::to_string(missed) +
                          " I/O cycles (" + std::to_string(parser.malformed()) + " malformed so far)");
      }
      engaged = homed && position_known && (buttons & config_.deadman_buttons) != 0;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        Status& s = status_;
        ++s.cycles;
        s.packets = parser.packets();
        s.malformed = parser.malformed();
        if (fresh) {
          s.homed = homed;
          s.buttons = buttons;
          s.position = position;
        }
        s.force = force;
        s.max_force = std::max(s.max_force, force.norm());
        if (cueing) ++s.cue_cycles;
      }
      next += period;
      const Clock::time_point now = Clock::now();
      if (now - next > 20 * period) next = now;  // descheduled: no burst to catch up
      std::this_thread::sleep_until(next);
    }
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(mutex_);
    stop(e.what());
  }
  // Zero torque on the way out, whatever happened (best effort: the device may be gone).
  try {
    encode(HostPacket(), packet);
    transport_->write(packet, sizeof packet);
  } catch (const std::exception&) {
  }
  std::lock_guard<std::mutex> lock(mutex_);
  status_.force.setZero();
}

MasterReading FalconMaster::read(double, const SlaveView&) {
  std::lock_guard<std::mutex> lock(mutex_);
  MasterReading r;
  if (!fault_.empty() || !status_.homed) return r;  // released
  Eigen::Vector3d offset = toReadingAxes(status_.position - config_.centre);
  for (int k = 0; k < 3; ++k)
    offset[k] = std::clamp(offset[k], -config_.max_displacement, config_.max_displacement);
  r.position = offset;
  r.enabled = (status_.buttons & config_.deadman_buttons) != 0;
  return r;
}

void FalconMaster::feedback(const HapticCue& cue) {
  std::lock_guard<std::mutex> lock(mutex_);
  cue_ = cue;
  cue_time_ = Clock::now();
}

std::string FalconMaster::fault() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return fault_;
}

FalconMaster::Status FalconMaster::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

std::vector<std::pair<std::string, double>> FalconMaster::counters() const {
  const Status s = status();
  return {{"io_cycles", double(s.cycles)},
          {"packets", double(s.packets)},
          {"malformed_packets", double(s.malformed)},
          {"max_force_n", s.max_force},
          {"cue_cycles", double(s.cue_cycles)},
          {"homed", s.homed ? 1.0 : 0.0}};
}

}  // namespace clearview
