#pragma once
/// \file spacemouse_master.h
/// A 3Dconnexion SpaceMouse as the master device, through the spacenavd daemon (the free driver, Debian
/// package spacenavd): the cap's translation is the handle's displacement, its left button the dead-man
/// (held: teleoperation on).
///
/// Written against the daemon's socket protocol (version 0: each event is eight 32-bit integers, a motion
/// [0, x, y, z, rx, ry, rz, period] or a button [1 press | 2 release, number, ...]) rather than through
/// libspnav: Debian 12's libspnav 1.0 has the socket path /var/run/spnav.sock compiled in (only later
/// versions read SPNAV_SOCKET), so it could not be tested against a stand-in daemon; the protocol is eight
/// integers.

#include "teleop/master_device.h"

#include <string>

namespace clearview {

class SpaceMouseMaster : public MasterDevice {
 public:
  struct Config {
    std::string socket = "/var/run/spnav.sock";
    double full_scale = 350.0;       ///< raw translation at full deflection (spacenavd's usual range)
    double max_displacement = 0.02;  ///< m of handle displacement at full deflection
    int deadman_button = 0;
  };
  /// Connects to the daemon. Throws std::runtime_error naming the socket when it cannot.
  explicit SpaceMouseMaster(const Config& config);
  ~SpaceMouseMaster() override;
  SpaceMouseMaster(const SpaceMouseMaster&) = delete;
  SpaceMouseMaster& operator=(const SpaceMouseMaster&) = delete;

  std::string name() const override { return "spacemouse (" + config_.socket + ")"; }
  /// Drains the daemon's events (non-blocking) and returns the latest state.
  MasterReading read(double t, const SlaveView& slave) override;
  bool connected() const { return fd_ >= 0; }

 private:
  Config config_;
  int fd_ = -1;
  MasterReading reading_;
  char pending_[32];
  size_t pending_size_ = 0;  ///< bytes of a partly received event
};

}  // namespace clearview
