#include "teleop/falcon_emulator.h"

#include "teleop/falcon_kinematics.h"

#include <Eigen/LU>

#include <algorithm>
#include <chrono>

namespace clearview {

using namespace falcon;

FalconEmulator::FalconEmulator(const Config& config)
    : config_(config),
      homing_held_(config.homing_held),
      mode_(config.firmware_running ? Mode::running : Mode::boot),
      random_(config.seed) {}

void FalconEmulator::check() const {
  if (unplugged_)
    throw FalconError("falcon: USB transfer failed: LIBUSB_ERROR_NO_DEVICE (the device is gone)");
}

void FalconEmulator::setHand(const Eigen::Vector3d& hand, uint8_t buttons) {
  std::lock_guard<std::mutex> lock(mutex_);
  hand_ = hand;
  buttons_ = buttons;
}

void FalconEmulator::setScript(HandScript script) {
  std::lock_guard<std::mutex> lock(mutex_);
  script_ = std::move(script);
}

void FalconEmulator::control(uint8_t request, uint16_t value) {
  check();
  std::lock_guard<std::mutex> lock(mutex_);
  switch (request) {
    case kReset:
      if (value == kPurgeRx) out_.clear();  // the chip's receive buffer: what the device sent
      if (value == kPurgeTx) boot_in_.clear();
      break;
    case kModemControl:
      if (value == kDtrHigh && !dtr_ && baud_ == kBaudFirmwareCheck) {  // the DTR pulse resets the DSP
        mode_ = Mode::boot;
        ++loads_;
        firmware_bytes_ = 0;
        homed_ = false;
        homing_packets_ = 0;
      }
      if ((value & 0x0100) != 0) dtr_ = (value & 0x1) != 0;
      break;
    case kBaudRate:
      baud_ = value;
      if (mode_ == Mode::loading && value == kBaudNormal && firmware_bytes_ > 0) mode_ = Mode::running;
      break;
    case kLatencyTimer:
      latency_ = value;
      break;
    default:
      break;
  }
}

void FalconEmulator::write(const uint8_t* data, size_t size) {
  check();
  std::lock_guard<std::mutex> lock(mutex_);
  for (size_t i = 0; i < size; ++i) {
    const uint8_t byte = data[i];
    switch (mode_) {
      case Mode::boot:
      case Mode::answered:
        if (mode_ == Mode::answered && byte == kLoadQuery && baud_ == kBaudFirmwareLoad && !dtr_) {
          out_.push_back(kLoadQuery);
          mode_ = Mode::loading;
          break;
        }
        boot_in_.push_back(byte);
        if (boot_in_.size() >= 3 &&
            std::equal(kHandshakeQuery.begin(), kHandshakeQuery.end(), boot_in_.end() - 3)) {
          boot_in_.clear();
          if (baud_ != kBaudFirmwareCheck || !dtr_) break;  // not listening at this rate
          if (config_.faults.leading_zero) out_.push_back(0x00);
          for (uint8_t b : kHandshakeReply)
            out_.push_back(b);
          if (config_.faults.wrong_handshake)
            out_.back() = 0x0e;  // a wrong last byte
          else
            mode_ = Mode::answered;
        }
        break;
      case Mode::loading: {
        const bool corrupt =
            firmware_bytes_ == config_.faults.corrupt_echo_at && loads_ <= config_.faults.corrupt_loads;
        out_.push_back(corrupt ? static_cast<uint8_t>(byte ^ 0x5a) : byte);
        ++firmware_bytes_;
        break;
      }
      case Mode::running:
        if (host_parser_.feed(&byte, 1) > 0) answer(host_parser_.latest());
        break;
    }
  }
  data_ready_.notify_all();
}

void FalconEmulator::answer(const HostPacket& p) {
  ++io_packets_;
  const auto now = std::chrono::steady_clock::now();
  if (!clock_started_) {
    clock_started_ = true;
    t0_ = now;
  }
  if (script_) script_(std::chrono::duration<double>(now - t0_).count(), hand_, buttons_);
  leds_ = p.flags & (kLedGreen | kLedBlue | kLedRed);
  if ((p.flags & kHomingMode) && !homed_ && !homing_held_ && ++homing_packets_ >= config_.home_after)
    homed_ = true;

  // The motors' torques (libnifalcon's scale: command = -10000 tau) push the grip against the hand:
  // F = J^-T tau at the grip, and the grip sits where the hand's spring balances it.
  Eigen::Vector3d theta, tau;
  for (int m = 0; m < 3; ++m)
    tau[m] = -p.motor[m] / 10000.0;
  Eigen::Matrix3d J;
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  if (FalconKinematics::inverse(grip_, theta) && FalconKinematics::jacobian(grip_, theta, J))
    force = J.transpose().fullPivLu().solve(tau);
  max_force_step_ = std::max(max_force_step_, (force - force_).norm());
  force_ = force;
  max_force_ = std::max(max_force_, force.norm());
  grip_ = hand_ + force / config_.hand_stiffness;

  if (config_.faults.silent_after >= 0 && io_packets_ > config_.faults.silent_after) return;
  DevicePacket d;
  if (!FalconKinematics::inverse(grip_, theta)) theta.setZero();  // beyond reach: the stops
  static constexpr int kUnhomedError[3] = {400, -250, 300};       // counts off before homing
  for (int m = 0; m < 3; ++m) {
    long count = FalconKinematics::angleToEncoder(theta[m]) + (homed_ ? 0 : kUnhomedError[m]);
    d.encoder[m] = static_cast<int16_t>(std::clamp<long>(count, -32768, 32767));
  }
  d.buttons = buttons_;
  d.homed = homed_ ? kAllHomed : 0;
  if (config_.faults.garbage_rate > 0 &&
      std::uniform_real_distribution<double>(0, 1)(random_) < config_.faults.garbage_rate) {
    const int n = std::uniform_int_distribution<int>(1, 20)(random_);
    for (int k = 0; k < n; ++k)  // stray bytes, a cut-off packet start among them
      out_.push_back(k == n / 2 ? '<'
                                : static_cast<uint8_t>(std::uniform_int_distribution<int>(0, 255)(random_)));
  }
  uint8_t bytes[kPacketSize];
  encode(d, bytes);
  out_.insert(out_.end(), bytes, bytes + kPacketSize);
}

size_t FalconEmulator::read(uint8_t* data, size_t capacity, int timeout_ms) {
  check();
  std::unique_lock<std::mutex> lock(mutex_);
  if (out_.empty()) {  // the chip sends its status bytes alone when its latency timer runs out
    data_ready_.wait_for(lock,
                         std::chrono::milliseconds(std::min<int>(timeout_ms, std::max<int>(1, latency_))));
    if (unplugged_)
      throw FalconError("falcon: USB transfer failed: LIBUSB_ERROR_NO_DEVICE (the device is gone)");
  }
  size_t n = 0;
  const size_t per_packet = config_.faults.split > 0 ? std::min(config_.faults.split, size_t{62}) : 62;
  do {
    if (capacity - n < kStatusBytes) break;
    data[n++] = 0x31;  // modem status, line status: what an idle FT232 reports
    data[n++] = 0x60;
    for (size_t k = 0; k < per_packet && !out_.empty() && n < capacity; ++k) {
      data[n++] = out_.front();
      out_.pop_front();
    }
  } while (!out_.empty() && config_.faults.split == 0 && capacity - n >= kUsbPacketSize);
  return n;
}

Eigen::Vector3d FalconEmulator::force() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return force_;
}
double FalconEmulator::maxForce() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return max_force_;
}
double FalconEmulator::maxForceStep() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return max_force_step_;
}
Eigen::Vector3d FalconEmulator::grip() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return grip_;
}
long FalconEmulator::ioPackets() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return io_packets_;
}
long FalconEmulator::firmwareBytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return firmware_bytes_;
}
uint8_t FalconEmulator::leds() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return leds_;
}
bool FalconEmulator::homed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return homed_;
}

}  // namespace clearview
