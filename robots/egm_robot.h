#pragma once
/// \file egm_robot.h
/// The dual-arm robot over ABB Externally Guided Motion: the PC is the UDP server, one channel (port) per
/// arm, the robot controller sends an EgmRobot every 4 ms and gets an EgmSensor back with joint position
/// and velocity references (robots/egm_codec.h for the wire format).
///
/// Safety, in the driver, whatever the controller above asks:
/// - references are always finite, within the position and velocity limits, change by at most the
///   acceleration limit per step (velocity) and stay within `max_lead` of the measured joints (no jumps);
/// - no datagram from an arm for `watchdog` seconds, a non-finite command, or a robot that leaves the
///   running EGM state is a fault: the velocity references then ramp to zero within the acceleration
///   limits (sent on the driver's own 4 ms clock to the last robot address if the robot is silent) and
///   commands are ignored until rearm();
/// - a session restart (sequence number back to 0) resynchronises the references to the feedback;
/// - stale or duplicate datagrams (sequence number not increasing), malformed ones, and datagrams from any
///   address but the configured robot's (or, within a session, from another port) are ignored and counted.

#include "robots/dual_arm_model.h"
#include "robots/robot.h"

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace clearview {

struct EgmConfig {
  std::string robot_host = "127.0.0.1";  ///< the robot controller's IPv4 address
  std::string bind_host = "0.0.0.0";     ///< the PC's address to listen on
  int port_left = 6511, port_right = 6512;
  double period = 0.004;         ///< s, the robot's EGM sample time
  double watchdog = 0.05;        ///< s without a datagram from an arm -> fault
  double max_lead = 0.05;        ///< rad, largest position reference ahead of the measured joint
  double limit_margin = 0.02;    ///< rad, references stay this far inside the position limits
  double velocity_filter = 0.3;  ///< weight of the newest finite difference in the measured velocity
};

/// Counters of one arm's channel.
struct EgmChannelStats {
  long received = 0;   ///< datagrams accepted
  long replies = 0;    ///< EgmSensor datagrams sent
  long malformed = 0;  ///< not a usable EgmRobot
  long stale = 0;      ///< sequence number not above the last one (reordered or duplicated)
  long foreign = 0;    ///< from another address or port
  long restarts = 0;   ///< sessions (re)started (sequence number 0)
  long watchdog_trips = 0;
};

class EgmRobot : public Robot {
 public:
  /// Binds both ports (throws std::runtime_error naming the port if it cannot) and starts the driver's
  /// thread. `model` gives the limits and which arm carries the camera.
  EgmRobot(const DualArmModel& model, const EgmConfig& config);
  ~EgmRobot() override;  ///< ramps nothing: call stop() first for a controlled stop

  RobotState state() const override;
  void send(const JointCommand& command) override;
  std::vector<Fault> takeFaults() override;

  /// Both arms have a running session (datagrams within the watchdog, EGM running).
  bool connected() const;
  /// Faulted or stopped: references ramping to zero, commands ignored.
  bool stopped() const;
  /// Ramps to zero as after a fault (Ctrl-C, e-stop), without reporting one.
  void stop();
  /// Accepts commands again after a fault or stop(), from the measured state.
  void rearm();
  EgmChannelStats stats(ArmSide side) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace clearview
