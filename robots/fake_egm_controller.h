#pragma once
/// \file fake_egm_controller.h
/// A stand-in for the ABB robot controller on the EGM protocol, for testing the driver without a robot: two
/// UDP clients (one per arm) that send EgmRobot datagrams at 250 Hz to the driver's ports, apply the
/// EgmSensor references they get back with EGM's joint control law (speed = k (q_ref - q) + speed_ref),
/// integrate their joints, and inject faults on the way. Every reference received is checked: finite, within
/// the limits given, no jump.

#include "robots/dual_arm_model.h"

#include <array>
#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace clearview {

struct FakeEgmFaults {
  double loss = 0;         ///< probability of dropping a datagram, either way
  double delay_ms = 0;     ///< added to every robot datagram
  double jitter_ms = 0;    ///< uniform 0..jitter added on top
  double reorder = 0;      ///< probability that a datagram is held back and sent after the next
  double duplicate = 0;    ///< probability that a datagram is sent twice
  double truncated = 0;    ///< probability that a datagram is cut short
  double garbage = 0;      ///< probability of an extra datagram of random bytes
  double foreign = 0;      ///< probability of an extra, wrong datagram from another port
  double restart_at = -1;  ///< s: the session restarts (sequence number 0, new port); < 0: never
  double silence_from = -1, silence_to = -1;  ///< s: the robot sends nothing in this window
};

/// What the fake controller saw of the driver's references, per arm.
struct FakeEgmChecks {
  long references = 0;
  long non_finite = 0;
  long beyond_limits = 0;     ///< position or velocity reference outside the limits
  long jumps = 0;             ///< velocity reference changing faster than the acceleration limit allows
  double max_speed_ref = 0;   ///< rad/s, largest |speed reference| received
  double last_speed_ref = 0;  ///< rad/s, largest |speed reference| of the latest reference
};

class FakeEgmController {
 public:
  struct Config {
    std::string driver_host = "127.0.0.1";
    int port_left = 6511, port_right = 6512;
    double period = 0.004;
    double position_gain = 5.0;  ///< EGM's default proportional position gain, 1/s
    std::array<ArmVector, 2> q0{ArmVector::Zero(), ArmVector::Zero()};  ///< by ArmSide, chain order, rad
    std::array<ArmVector, 2> lower, upper, vmax, amax;                  ///< limits to check against
    unsigned seed = 1;
    FakeEgmFaults faults;
    /// Takes the initial joints (QP layout) and every limit from a robot model.
    void setRobot(const DualArmModel& model, const JointVector& q);
  };
  explicit FakeEgmController(const Config& config);
  ~FakeEgmController();  ///< stops the thread

  /// The robot's joints (chain order, rad) and its session time.
  ArmVector position(ArmSide side) const;
  ArmVector speed(ArmSide side) const;
  double time() const;
  FakeEgmChecks checks(ArmSide side) const;
  long sent(ArmSide side) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace clearview
