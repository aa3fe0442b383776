#pragma once
/// \file master_device.h
/// Master devices: whatever the operator holds. Each reports a position of its handle (m, in the device's own
/// frame, centred at rest) and a dead-man button; MasterMapping turns that into the TCP velocity reference in
/// the camera frame, as in the paper (Section V: "mapping the master position to the slave TCP velocity
/// expressed in the camera frame").

#include <Eigen/Geometry>

#include <string>
#include <utility>
#include <vector>

namespace clearview {

struct MasterReading {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< handle displacement from its centre, m
  bool enabled = false;                                ///< dead-man (enable) button held
};

/// What a device may need to know about the slave (only the simulator's scripted operator uses it).
struct SlaveView {
  Eigen::Vector3d b_tcp = Eigen::Vector3d::Zero();    ///< TCP position in the robot base frame
  Eigen::Matrix3d bRc = Eigen::Matrix3d::Identity();  ///< camera orientation in the base frame
};

/// What the controller did with the last command, for a device that can push back (the Falcon): the
/// master's velocity reference minus the TCP's velocity, in the frame of MasterReading::position (m/s), and
/// whether the controller is holding the tool back on purpose (a collision slide, the camera held).
struct HapticCue {
  Eigen::Vector3d velocity_error = Eigen::Vector3d::Zero();
  bool held = false;
};

class MasterDevice {
 public:
  virtual ~MasterDevice() = default;
  virtual std::string name() const = 0;
  /// The reading at time t (s).
  virtual MasterReading read(double t, const SlaveView& slave) = 0;
  /// The controller's answer to the last reading (once per control tick); devices without force ignore it.
  virtual void feedback(const HapticCue&) {}
  /// A fault that stopped the device (it then reads as released), "" while it works. Cheap when "".
  virtual std::string fault() const { return {}; }
  /// Named figures for the run's summary (packets, forces); none by default.
  virtual std::vector<std::pair<std::string, double>> counters() const { return {}; }
};

/// Master handle position -> TCP velocity reference in the camera frame: \f$ v_c = k\,R_{cm}\,x_m \f$ with a
/// deadband, a speed limit and an acceleration (rate) limit. The device frame is aligned with the camera
/// frame by R_cm (identity: pushing the handle "right" moves the tool right in the image).
class MasterMapping {
 public:
  struct Config {
    double gain = 5.0;              ///< (m/s) per m of handle displacement
    double deadband = 0.002;        ///< m of handle displacement ignored around the centre
    double max_speed = 0.10;        ///< m/s
    double max_acceleration = 1.0;  ///< m/s^2
    Eigen::Matrix3d cRm = Eigen::Matrix3d::Identity();
  };
  explicit MasterMapping(const Config& config) : config_(config) {}

  /// The velocity reference for this reading, rate-limited from the previous one over dt (s).
  Eigen::Vector3d map(const MasterReading& reading, double dt);
  const Config& config() const { return config_; }

 private:
  Config config_;
  Eigen::Vector3d last_ = Eigen::Vector3d::Zero();
};

}  // namespace clearview
