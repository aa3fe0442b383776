// Master devices and the master -> camera-frame TCP velocity mapping.

#include "teleop/gamepad_master.h"
#include "teleop/keyboard_master.h"
#include "teleop/master_factory.h"
#include "teleop/spacemouse_master.h"

#include <SDL.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <thread>
#include "teleop/scripted_master.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <tuple>

namespace clearview {
namespace {

TEST(MasterMapping, DeadbandGainSpeedAndRateLimits) {
  MasterMapping::Config c;
  c.gain = 5.0;
  c.deadband = 0.002;
  c.max_speed = 0.1;
  c.max_acceleration = 1.0;
  MasterMapping m(c);
  MasterReading r;
  r.enabled = true;
  r.position << 0.001, 0, 0;  // inside the deadband
  EXPECT_EQ(m.map(r, 0.004).norm(), 0.0);
  // Beyond it: gain * (|x| - deadband), reached through the rate limit (1 m/s^2 -> 4 mm/s per tick).
  r.position << 0.012, 0, 0;
  Eigen::Vector3d v;
  for (int k = 0; k < 100; ++k)
    v = m.map(r, 0.004);
  EXPECT_NEAR(v.x(), 5.0 * 0.010, 1e-12);
  MasterMapping fresh(c);
  EXPECT_NEAR(fresh.map(r, 0.004).norm(), 0.004, 1e-12);  // first tick: limited by the rate
  // Saturation at max_speed, in the direction of the handle.
  r.position << 0.0, 0.06, 0.08;
  for (int k = 0; k < 200; ++k)
    v = m.map(r, 0.004);
  EXPECT_NEAR(v.norm(), 0.1, 1e-12);
  EXPECT_NEAR(v.normalized().dot(Eigen::Vector3d(0, 0.6, 0.8)), 1.0, 1e-12);
  // Dead-man released: back to zero (rate-limited).
  r.enabled = false;
  for (int k = 0; k < 100; ++k)
    v = m.map(r, 0.004);
  EXPECT_EQ(v.norm(), 0.0);
}

TEST(ScriptedMaster, SteersThroughTheWaypointsInTheCameraFrame) {
  ScriptedMaster::Config c;
  c.waypoints = {Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(0.1, 0.1, 0)};
  c.speed = 0.05;
  MasterMapping::Config mc;
  mc.max_acceleration = 100.0;
  ScriptedMaster master(c, mc);
  MasterMapping mapping(mc);
  SlaveView view;
  view.bRc = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const double dt = 0.004;
  double t = 0;
  for (; t < 20 && master.currentWaypoint() < 2; t += dt) {
    const Eigen::Vector3d v_c = mapping.map(master.read(t, view), dt);
    view.b_tcp += view.bRc * v_c * dt;  // an ideal slave that follows the reference in the camera frame
    ASSERT_LE(v_c.norm(), c.speed + 1e-9);
  }
  EXPECT_EQ(master.currentWaypoint(), 2u);
  EXPECT_LT((view.b_tcp - c.waypoints.back()).norm(), c.reach_tolerance);
  EXPECT_LT(t, 6.0);                                     // 0.2 m at 5 cm/s with the slow-downs
  EXPECT_EQ(master.read(t, view).position.norm(), 0.0);  // done: handle centred
}

TEST(ScriptedMaster, MovesOnFromAWaypointTheToolIsHeldNear) {
  // The TCP stands still 8 mm from the first waypoint (twice the reach tolerance): held back by the
  // controller for held_time, the operator moves on; not held, or held 18 mm away, it keeps steering there.
  // The goal (the last waypoint) is never taken as reached that way.
  for (const auto& [held, offset, moves_on] :
       {std::tuple{true, 0.008, true}, std::tuple{false, 0.008, false}, std::tuple{true, 0.018, false}}) {
    ScriptedMaster::Config c;
    c.waypoints = {Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(0.1, 0.1, 0)};
    ASSERT_EQ(c.held_reach, 0.015);
    ScriptedMaster master(c, MasterMapping::Config());
    SlaveView view;
    view.b_tcp = c.waypoints[0] - Eigen::Vector3d(offset, 0, 0);
    HapticCue cue;
    cue.held = held;
    double t = 0;
    for (; t < 0.45; t += 0.004) {
      master.read(t, view);
      master.feedback(cue);
    }
    EXPECT_EQ(master.currentWaypoint(), 0u) << "before held_time";
    for (; t < 2.0; t += 0.004) {
      master.read(t, view);
      master.feedback(cue);
    }
    EXPECT_EQ(master.currentWaypoint(), moves_on ? 1u : 0u) << "held " << held << ", " << offset << " m";
    // Held 5 mm from the goal itself (beyond its 4 mm reach tolerance): the goal is not taken as reached.
    view.b_tcp = c.waypoints[1] - Eigen::Vector3d(0.005, 0, 0);
    for (; t < 4.0; t += 0.004) {
      master.read(t, view);
      master.feedback(cue);
    }
    EXPECT_EQ(master.currentWaypoint(), moves_on ? 1u : 0u) << "held " << held << ", " << offset << " m";
  }
}

TEST(CsvReplayMaster, InterpolatesAndValidates) {
  namespace fs = std::filesystem;
  const fs::path file = fs::temp_directory_path() / "clearview_master.csv";
  std::ofstream(file) << "t,x,y,z,enabled\n0,0,0,0,1\n1,0.01,0,0,1\n2,0.01,0.02,0,0\n";
  CsvReplayMaster replay(file.string());
  const MasterReading r = replay.read(0.5, SlaveView());
  EXPECT_NEAR(r.position.x(), 0.005, 1e-12);
  EXPECT_TRUE(r.enabled);
  EXPECT_TRUE(replay.read(1.5, SlaveView()).enabled);  // the button's state is held until the next sample
  EXPECT_NEAR(replay.read(1.5, SlaveView()).position.y(), 0.01, 1e-12);
  EXPECT_EQ(replay.read(5.0, SlaveView()).position.norm(), 0.0);  // after the recording: let go
  std::ofstream(file) << "t,x,y,z\n0,0,0,0\n0,1,1\n";
  try {
    CsvReplayMaster bad(file.string());
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(file.string() + ":3: expected t,x,y,z"), std::string::npos)
        << e.what();
  }
  std::ofstream(file) << "t,x,y,z\n1,0,0,0\n0.5,0,0,0\n";
  EXPECT_THROW(CsvReplayMaster(file.string()), std::runtime_error);  // time must increase
}

TEST(KeyboardMaster, KeysNudgeTheHandleAndToggleTheDeadMan) {
  KeyboardMaster k(0.005, 0.012);
  const SlaveView view;
  EXPECT_FALSE(k.read(0, view).enabled);
  EXPECT_TRUE(k.key(" "));
  EXPECT_TRUE(k.read(0, view).enabled);
  k.key("d");
  k.key("d");
  k.key("w");
  k.key("f");
  MasterReading r = k.read(0, view);
  EXPECT_NEAR(r.position.x(), 0.010, 1e-12);
  EXPECT_NEAR(r.position.y(), -0.005, 1e-12);  // up in the image
  EXPECT_NEAR(r.position.z(), 0.005, 1e-12);
  k.key("d");
  k.key("d");  // clamped at 12 mm
  EXPECT_NEAR(k.read(0, view).position.x(), 0.012, 1e-12);
  EXPECT_FALSE(k.key("z"));
  k.key("c");
  EXPECT_TRUE(k.read(0, view).position.isZero());
  k.key(" ");
  EXPECT_FALSE(k.read(0, view).enabled);
  // Through the mapping: right in the image at gain x displacement.
  MasterMapping::Config mc;
  mc.max_acceleration = 1e6;
  MasterMapping m(mc);
  k.key(" ");
  k.key("d");
  EXPECT_NEAR(m.map(k.read(0, view), 0.004).x(), mc.gain * (0.005 - mc.deadband), 1e-9);
}

// SDL's virtual joystick stands in for a real gamepad: the same game controller API, sticks and buttons
// set by the test.
TEST(GamepadMaster, SticksMoveTheHandleAndTheShoulderButtonIsTheDeadMan) {
  ASSERT_EQ(SDL_Init(SDL_INIT_GAMECONTROLLER), 0) << SDL_GetError();
  const int index = SDL_JoystickAttachVirtual(SDL_JOYSTICK_TYPE_GAMECONTROLLER, SDL_CONTROLLER_AXIS_MAX,
                                              SDL_CONTROLLER_BUTTON_MAX, 0);
  ASSERT_GE(index, 0) << SDL_GetError();
  SDL_Joystick* stick = SDL_JoystickOpen(index);
  ASSERT_NE(stick, nullptr) << SDL_GetError();
  {
    GamepadMaster::Config cfg;
    cfg.index = index;
    cfg.max_displacement = 0.02;
    cfg.deadzone = 0.1;
    GamepadMaster pad(cfg);
    const SlaveView view;
    MasterReading r = pad.read(0, view);
    EXPECT_FALSE(r.enabled);
    EXPECT_TRUE(r.position.isZero());
    SDL_JoystickSetVirtualAxis(stick, SDL_CONTROLLER_AXIS_LEFTX, 32767);
    SDL_JoystickSetVirtualAxis(stick, SDL_CONTROLLER_AXIS_LEFTY, -16384);
    SDL_JoystickSetVirtualAxis(stick, SDL_CONTROLLER_AXIS_RIGHTY, 2000);  // inside the deadzone
    SDL_JoystickSetVirtualButton(stick, SDL_CONTROLLER_BUTTON_RIGHTSHOULDER, 1);
    r = pad.read(0, view);
    EXPECT_TRUE(r.enabled);
    EXPECT_NEAR(r.position.x(), 0.02, 1e-9);
    EXPECT_NEAR(r.position.y(), -0.02 * (16384 / 32767.0 - 0.1) / 0.9, 1e-6);
    EXPECT_EQ(r.position.z(), 0.0);
    SDL_JoystickSetVirtualButton(stick, SDL_CONTROLLER_BUTTON_RIGHTSHOULDER, 0);
    EXPECT_FALSE(pad.read(0, view).enabled);
  }
  GamepadMaster::Config missing;
  missing.index = 7;
  EXPECT_THROW(GamepadMaster{missing}, std::runtime_error);
  SDL_JoystickClose(stick);
  SDL_JoystickDetachVirtual(index);
  SDL_Quit();
}

// A stand-in spacenavd on a socket of our own: motion and button events in the daemon's protocol, one of
// them split across two writes, then the daemon going away.
TEST(SpaceMouseMaster, TheCapMovesTheHandleAndButtonZeroIsTheDeadMan) {
  const std::string path = (std::filesystem::temp_directory_path() / "clearview-spnav-test.sock").string();
  std::filesystem::remove(path);
  const int listener = socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  ASSERT_EQ(bind(listener, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  ASSERT_EQ(listen(listener, 1), 0);
  SpaceMouseMaster::Config cfg;
  cfg.socket = path;
  cfg.full_scale = 350;
  cfg.max_displacement = 0.02;
  SpaceMouseMaster mouse(cfg);
  const int daemon = accept(listener, nullptr, nullptr);
  ASSERT_GE(daemon, 0);
  auto send = [&](std::initializer_list<int32_t> values, size_t split = 0) {
    int32_t ev[8] = {0};
    std::copy(values.begin(), values.end(), ev);
    const char* bytes = reinterpret_cast<const char*>(ev);
    if (split) {
      ASSERT_EQ(write(daemon, bytes, split), static_cast<ssize_t>(split));
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      (void)mouse.read(0, SlaveView());  // half an event: nothing yet
    }
    ASSERT_EQ(write(daemon, bytes + split, sizeof ev - split), static_cast<ssize_t>(sizeof ev - split));
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  };
  const SlaveView view;
  EXPECT_FALSE(mouse.read(0, view).enabled);
  send({0, 175, -350, 70, 0, 0, 0, 16}, 12);
  MasterReading r = mouse.read(0, view);
  EXPECT_NEAR(r.position.x(), 0.01, 1e-12);
  EXPECT_NEAR(r.position.y(), 0.02, 1e-12);  // cap pushed down: the tool moves down in the image
  EXPECT_NEAR(r.position.z(), -0.004, 1e-12);
  EXPECT_FALSE(r.enabled);
  send({1, 0});  // button 0 pressed
  EXPECT_TRUE(mouse.read(0, view).enabled);
  send({1, 1});  // another button: no effect
  send({2, 0});  // released
  EXPECT_FALSE(mouse.read(0, view).enabled);
  send({1, 0});
  EXPECT_TRUE(mouse.read(0, view).enabled);
  close(daemon);  // the daemon goes away: the dead-man drops, the handle recentres
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  r = mouse.read(0, view);
  EXPECT_FALSE(r.enabled);
  EXPECT_TRUE(r.position.isZero());
  EXPECT_FALSE(mouse.connected());
  close(listener);
  std::filesystem::remove(path);
  cfg.socket = path;  // nobody listening now
  EXPECT_THROW(SpaceMouseMaster{cfg}, std::runtime_error);
}

TEST(MasterFactory, NamesAreCheckedAndDevicesOpened) {
  for (const char* good : {"scripted", "keyboard", "gamepad", "gamepad:0", "gamepad:12", "spacemouse",
                           "spacemouse:/tmp/spnav.sock"})
    EXPECT_NO_THROW(checkMasterDeviceName(good)) << good;
  for (const char* bad :
       {"", "joystick", "gamepadX", "gamepad:", "gamepad:-1", "gamepad:1a", "spacemouse:"}) {
    try {
      checkMasterDeviceName(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).rfind(std::string("master = ") + bad + ": ", 0), 0u) << e.what();
    }
  }
  EXPECT_EQ(createMasterDevice("scripted"), nullptr);  // the scenario's own operator
  const auto keyboard = createMasterDevice("keyboard");
  ASSERT_NE(dynamic_cast<KeyboardMaster*>(keyboard.get()), nullptr);
  // A device that is not there: the open fails with the device's own reason.
  const std::string socket = (std::filesystem::temp_directory_path() / "clearview-no-spnav.sock").string();
  try {
    createMasterDevice("spacemouse:" + socket);
    ADD_FAILURE() << "opened a SpaceMouse without spacenavd";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(socket), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace clearview
