#pragma once
/// \file falcon_master.h
/// A Novint Falcon as the master device (the paper's), with haptics the paper did not have.
///
/// Start-up: if the device does not answer I/O packets, its firmware is loaded (the user's copy of Novint's,
/// never shipped: falcon_protocol.h); then an I/O thread exchanges packets at io_rate_hz (1 kHz): encoder
/// counts -> forward kinematics -> grip position, buttons; force -> J^T F -> motor torques. The homing bit
/// is sent until the three motors report homed (the operator pulls the grip out and pushes it in; the blue
/// LED is on meanwhile): no force and no command before that.
///
/// Reading: the grip's displacement from the workspace centre, in the camera's axes (device x right -> image
/// right, device y up -> image up, pushing the grip into the device -> away from the camera), and the
/// dead-man button held. Forces (device frame), all zero while the dead-man is released, before homing and
/// after any fault:
/// - a spring to the centre, \f$ F_s = -k_s (p - p_0) \f$: a position-to-velocity mapping needs a return;
/// - a cue when the controller holds the tool back, \f$ F_c = -k_c\,(\|e\| - e_0)^+\,e/\|e\| \f$ with e the
///   master's velocity reference minus the TCP's (HapticCue), so the operator feels the wall or the hold;
/// - the sum limited to max_force and its change to max_force_rate.
/// LEDs: blue until homed, then green, red while a cue acts or the controller says it holds the tool back
/// (HapticCue::held: a collision slide, the camera held).
/// A fault (a failed transfer, the cable pulled, watchdog_cycles cycles without a valid packet) stops the
/// thread after a zero-torque packet; the device then reads as released and fault() says why.

#include "teleop/falcon_protocol.h"
#include "teleop/master_device.h"

#include <atomic>
#include <memory>
#include <mutex>
#include <thread>

namespace clearview {

/// The force the Falcon applies, before the torques: spring + cue, limited in size and rate; zero when not
/// engaged. Pure, for the I/O thread and the tests.
struct FalconHaptics {
  double spring = 60.0;           ///< N/m towards the centre
  double cue_gain = 40.0;         ///< N per m/s of velocity error beyond cue_deadband
  double cue_deadband = 0.01;     ///< m/s: the servo's ordinary lag is not a hold
  double max_force = 4.0;         ///< N (the device is rated about 9 N)
  double max_force_rate = 200.0;  ///< N/s

  /// The force (device frame, N) for the grip at `offset` from the centre (device frame, m), the cue's
  /// velocity error (device frame, m/s), the last force and the cycle's dt (s).
  Eigen::Vector3d force(const Eigen::Vector3d& offset, const Eigen::Vector3d& cue_error, bool engaged,
                        const Eigen::Vector3d& last, double dt) const;
  /// The cue's part alone (zero inside the deadband).
  Eigen::Vector3d cue(const Eigen::Vector3d& cue_error) const;
};

class FalconMaster : public MasterDevice {
 public:
  struct Config {
    FalconHaptics haptics;
    Eigen::Vector3d centre{0.0, 0.0, 0.11};           ///< m, device frame: the middle of the grip's travel
    double max_displacement = 0.03;                   ///< m, the reading is clamped to this
    uint8_t deadman_buttons = falcon::kButtonCentre;  ///< any of these held = dead-man
    double io_rate_hz = 1000.0;
    int watchdog_cycles = 200;   ///< consecutive I/O cycles without a valid packet: fault
    double cue_timeout_s = 0.2;  ///< no feedback for this long: the cue stops (the spring stays)
  };
  /// Starts the device (see the file comment). Throws falcon::FalconError when the device cannot be
  /// started, std::invalid_argument when its firmware is needed and `firmware` is empty.
  FalconMaster(std::unique_ptr<falcon::FtdiTransport> transport, const std::vector<uint8_t>& firmware,
               const Config& config);
  /// Stops the I/O thread after a zero-torque packet.
  ~FalconMaster() override;
  FalconMaster(const FalconMaster&) = delete;
  FalconMaster& operator=(const FalconMaster&) = delete;

  std::string name() const override;
  MasterReading read(double t, const SlaveView& slave) override;
  void feedback(const HapticCue& cue) override;
  std::string fault() const override;
  std::vector<std::pair<std::string, double>> counters() const override;

  /// The I/O thread's view, for tests and the log.
  struct Status {
    bool homed = false;
    uint8_t buttons = 0;
    Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< grip, device frame, m
    Eigen::Vector3d force = Eigen::Vector3d::Zero();     ///< commanded, device frame, N
    long cycles = 0, packets = 0, malformed = 0;
    double max_force = 0;
    long cue_cycles = 0;
    bool firmware_loaded = false;  ///< this start-up loaded the firmware (it was not running)
  };
  Status status() const;

 private:
  void run();
  void stop(const std::string& why);  // with mutex_ held: records the fault

  std::unique_ptr<falcon::FtdiTransport> transport_;
  Config config_;
  std::string description_;
  mutable std::mutex mutex_;
  Status status_;
  std::string fault_;
  HapticCue cue_;
  std::chrono::steady_clock::time_point cue_time_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace clearview
