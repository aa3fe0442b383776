#pragma once
/// \file falcon_emulator.h
/// An in-process Novint Falcon behind the FTDI transport, for the tests and `--falcon-emulator`: it answers
/// the boot loader's handshake, echoes the firmware (any blob: it never runs it), then answers every I/O
/// packet with the encoder counts of a simulated grip through the inverse kinematics, the buttons and the
/// homed flags. The grip is held by a simulated hand (a spring of hand_stiffness to where the hand is), so
/// the motor torques the host sends move it. Faults on request: split packets, stray bytes, a wrong
/// handshake reply, a wrong firmware echo, silence, and the cable pulled.

#include "teleop/falcon_protocol.h"

#include <Eigen/Core>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <random>

namespace clearview {

class FalconEmulator : public falcon::FtdiTransport {
 public:
  struct Faults {
    size_t split = 0;           ///< > 0: the device's bytes come at most this many per USB packet
    double garbage_rate = 0.0;  ///< probability per answer of stray bytes before it
    bool wrong_handshake = false;
    bool leading_zero = true;     ///< the handshake reply led by 0x00 (as some hosts see it)
    long corrupt_echo_at = -1;    ///< this firmware byte is echoed wrong...
    int corrupt_loads = 1 << 30;  ///< ...in this many loads (from the first)
    long silent_after = -1;       ///< no answer after this many I/O packets (a hung device)
  };
  struct Config {
    Faults faults;
    bool firmware_running = false;  ///< powered with its firmware already loaded (started before)
    long home_after = 300;          ///< I/O packets with the homing bit before it reports homed
    bool homing_held = false;       ///< the operator has not made the homing motion yet (allowHoming())
    double hand_stiffness = 300.0;  ///< N/m, the hand on the grip
    unsigned seed = 1;
  };
  /// Where the hand holds the grip (device frame, m) and the buttons it presses, at time t (s) since the
  /// first I/O packet.
  using HandScript = std::function<void(double t, Eigen::Vector3d& hand, uint8_t& buttons)>;

  explicit FalconEmulator(const Config& config);

  void setHand(const Eigen::Vector3d& hand, uint8_t buttons);
  void setScript(HandScript script);
  /// The operator makes the homing motion: homing can complete (Config::homing_held).
  void allowHoming() { homing_held_ = false; }
  /// From now on every transfer fails as a removed device does.
  void unplug() { unplugged_ = true; }

  /// What the device did: the force on the grip (N, device frame) now, the largest and the largest change
  /// between two packets; the grip's position; counts.
  Eigen::Vector3d force() const;
  double maxForce() const;
  double maxForceStep() const;
  Eigen::Vector3d grip() const;
  long ioPackets() const;
  long firmwareBytes() const;
  uint8_t leds() const;
  bool homed() const;

  std::string describe() const override { return "emulated Falcon"; }
  void control(uint8_t request, uint16_t value) override;
  void write(const uint8_t* data, size_t size) override;
  size_t read(uint8_t* data, size_t capacity, int timeout_ms) override;

 private:
  enum class Mode { boot, answered, loading, running };
  void check() const;
  void answer(const falcon::HostPacket& p);  // with mutex_ held

  Config config_;
  std::atomic<bool> unplugged_{false};
  std::atomic<bool> homing_held_{false};
  mutable std::mutex mutex_;
  std::condition_variable data_ready_;
  Mode mode_;
  uint16_t baud_ = 0, latency_ = 16;
  bool dtr_ = false;
  std::vector<uint8_t> boot_in_;
  std::deque<uint8_t> out_;
  falcon::PacketParser<falcon::HostPacket> host_parser_;
  long firmware_bytes_ = 0, io_packets_ = 0, homing_packets_ = 0;
  int loads_ = 0;  ///< DTR pulses into the boot loader
  bool homed_ = false;
  uint8_t leds_ = 0;
  Eigen::Vector3d hand_{0, 0, 0.11}, grip_{0, 0, 0.11}, force_ = Eigen::Vector3d::Zero();
  uint8_t buttons_ = 0;
  double max_force_ = 0, max_force_step_ = 0;
  HandScript script_;
  bool clock_started_ = false;
  std::chrono::steady_clock::time_point t0_;
  std::mt19937 random_;
};

}  // namespace clearview
