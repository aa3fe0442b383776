#pragma once
/// \file egm_robot.h
/// The dual-arm robot over ABB Externally Guided Motion: the PC is the UDP server, one channel (port) per
/// arm, the robot controller sends an EgmRobot every 4 ms and gets an EgmSensor back with joint position
/// and velocity references (robots/egm_codec.h for the wire format).
///
/// Safety, in the driver, whatever the controller above asks and whatever arrives from the robot's address
/// (a stand-in, a misconfigured second controller or an attacker on the robot's network can send from it):
/// - references are always finite and within the position and velocity limits; from one reference to the
///   next the position moves by at most the speed limit and the velocity by at most the acceleration limit
///   times the periods between them (the reply's sequence number counts those periods); the position stays
///   within `max_lead` of the measured joints, approached at no more than the speed limit;
/// - references are built only from accepted feedback. A sample is rejected and counted (`implausible`) if a
///   joint is more than `limit_tolerance` outside its limits, moved faster than `speed_margin` times its
///   speed limit (plus `step_tolerance`) since the last accepted sample, or its time stamp disagrees with its
///   sequence number by more than `stamp_tolerance`; `max_rejections` in a row are a fault;
/// - sessions: the session's endpoint (address and port) is fixed while it lives. Within it a datagram is
///   accepted only if its sequence number is above the last one (up to `reorder_window` below: stale) and not
///   ahead of the clock: the sequence number may run at most `seqno_window` periods ahead of the wall-clock
///   time since the session began (a slowly adapted estimate of the link's least delay, so neither a
///   one-off jump nor a flood of increasing numbers is adopted). Anything else, including sequence number 0,
///   is a candidate for a new session: it is adopted only after `confirm` consecutive plausible datagrams
///   at the robot's pace (sequence numbers one or two apart, at most 1.5 periods early, consistent time
///   stamps, joints moving plausibly) from one port,
///   and only if the old session has been silent (no datagram accepted or stale) for `takeover` seconds,
///   with joints where the old session's last sample allows. With `robot_port_left/right` set, only that
///   port is ever heard. A new session starts from its measured joints, at rest;
/// - time: the reference advances by the sequence numbers accepted, which the clock check bounds by the
///   wall-clock time plus `seqno_window` periods (datagrams arriving faster than the robot's period do not
///   speed the motion up; at most 5 periods per reply after losses). Measured velocities are finite
///   differences over the robot's period times the sequence-number step, filtered (`velocity_filter`):
///   jitter of the robot's time stamps does not enter them;
/// - no accepted datagram from an arm for `watchdog` seconds, a non-finite command, or a robot that leaves
///   the running EGM state is a fault: the velocity references then ramp to zero within the acceleration
///   limits (sent on the driver's own 4 ms clock to the session's endpoint if the robot is silent) and
///   commands are ignored until rearm();
/// - nothing is ever sent but to the session's endpoint; datagrams from any address but the configured
///   robot's, and malformed ones, are ignored and counted.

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
  double watchdog = 0.05;        ///< s without an accepted datagram from an arm -> fault
  double max_lead = 0.05;        ///< rad, largest position reference ahead of the measured joint
  double limit_margin = 0.02;    ///< rad, references stay this far inside the position limits
  double velocity_filter = 0.3;  ///< weight of the newest finite difference in the measured velocity
  /// The robot's UDP source ports (its UDPUC "Local Port Number"); 0: not pinned (ABB's examples use 0,
  /// a port the controller picks), then a new session may come from another port, after `takeover`.
  int robot_port_left = 0, robot_port_right = 0;
  double takeover = 0.024;         ///< s of silence of the old session before a new one is adopted
  int confirm = 3;                 ///< consecutive plausible datagrams that make a new session
  double seqno_window = 4;         ///< periods a sequence number may run ahead of the clock
  int reorder_window = 16;         ///< sequence numbers this far below the last are stale, further: a restart
  double limit_tolerance = 0.02;   ///< rad a measured joint may lie outside its limits
  double speed_margin = 1.5;       ///< measured joint speed allowed, times the speed limit
  double step_tolerance = 0.002;   ///< rad of measurement noise allowed on top, per sample
  double stamp_tolerance = 0.010;  ///< s, |time stamp step - sequence step x period| allowed
  int max_rejections = 5;          ///< implausible samples in a row -> fault
};

/// Counters of one arm's channel.
struct EgmChannelStats {
  long received = 0;   ///< datagrams accepted
  long replies = 0;    ///< EgmSensor datagrams sent
  long malformed = 0;  ///< not a usable EgmRobot
  long stale = 0;    ///< sequence number at or up to `reorder_window` below the last (reordered, duplicated)
  long foreign = 0;  ///< from another address (or, when pinned, another port)
  /// Of a sequence that is not the session's and was not adopted as one (yet). Before the first session
  /// there is nothing to replace: the start's candidates are not counted (a loaded machine can break the
  /// first run of datagrams and start another).
  long pending = 0;
  long ahead = 0;        ///< of those, from the session's port with a sequence number ahead of the clock
  long implausible = 0;  ///< feedback rejected: joints out of limits or too fast, time stamps inconsistent
  long restarts = 0;     ///< sessions started (the first one included)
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
  bool connected() const override;
  /// "egm_left", "egm_right": each channel's EgmChannelStats by name.
  std::map<std::string, std::map<std::string, long>> linkCounters() const override;
  /// Faulted or stopped: references ramping to zero, commands ignored.
  bool stopped() const;
  /// Ramps to zero as after a fault (Ctrl-C, e-stop), without reporting one.
  void stop();
  /// Accepts commands again after a fault or stop(); the references go on from where they are.
  void rearm();
  EgmChannelStats stats(ArmSide side) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace clearview
