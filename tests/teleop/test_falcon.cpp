// The Novint Falcon master: kinematics, the packet codec, the start-up and I/O against the emulator, faults
// and the haptic limits. Nothing of Novint's is used: the firmware is a dummy blob the emulator echoes.

#include "teleop/falcon_emulator.h"
#include "teleop/falcon_kinematics.h"
#include "teleop/falcon_master.h"
#include "teleop/falcon_protocol.h"
#include "teleop/master_factory.h"

#include <gtest/gtest.h>

#include <chrono>
#include <deque>
#include <filesystem>
#include <fstream>
#include <thread>

#include <unistd.h>

namespace clearview {
namespace {

using namespace falcon;

// --- kinematics -------------------------------------------------------------------------------------

TEST(FalconKinematics, EncodersAtZeroPutTheGripOnTheAxisAt134mm) {
  const double theta0 = FalconKinematics::encoderToAngle(0);
  EXPECT_NEAR(theta0 * 180 / M_PI, 35.0, 1e-12);
  Eigen::Vector3d p;
  ASSERT_TRUE(FalconKinematics::forward(Eigen::Vector3d::Constant(theta0), Eigen::Vector3d(0, 0, 0.11), p));
  EXPECT_NEAR(p.x(), 0.0, 1e-9);
  EXPECT_NEAR(p.y(), 0.0, 1e-9);
  EXPECT_NEAR(p.z(), 0.1345, 5e-4);  // the documented figure, to its precision
  // 0.03643 deg per count.
  EXPECT_NEAR((FalconKinematics::encoderToAngle(1000) - theta0) * 180 / M_PI, 36.43, 0.01);
  for (long count : {-2000L, -1L, 0L, 7L, 1500L})
    EXPECT_EQ(FalconKinematics::angleToEncoder(FalconKinematics::encoderToAngle(static_cast<int>(count))),
              count);
}

TEST(FalconKinematics, ForwardUndoesInverseOverTheWorkspace) {
  int points = 0;
  // The usable cube (x, y within 4 cm of the axis, z 8-16 cm) on a 2 cm grid.
  for (double x = -0.04; x <= 0.0401; x += 0.02)
    for (double y = -0.04; y <= 0.0401; y += 0.02)
      for (double z = 0.08; z <= 0.1601; z += 0.02) {
        const Eigen::Vector3d p(x, y, z);
        Eigen::Vector3d theta, back;
        ASSERT_TRUE(FalconKinematics::inverse(p, theta)) << p.transpose();
        EXPECT_LT(FalconKinematics::constraints(p, theta).cwiseAbs().maxCoeff(), 1e-12);
        // From the centre, as the driver starts, and from the last point, as it runs.
        ASSERT_TRUE(FalconKinematics::forward(theta, Eigen::Vector3d(0, 0, 0.11), back)) << p.transpose();
        EXPECT_LT((back - p).norm(), 1e-9) << p.transpose();
        ++points;
      }
  EXPECT_EQ(points, 125);
  Eigen::Vector3d theta;
  EXPECT_FALSE(FalconKinematics::inverse(Eigen::Vector3d(0, 0, 0.5), theta));  // out of reach
}

TEST(FalconKinematics, JacobianMatchesFiniteDifferencesOfTheForwardKinematics) {
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0, 0, 0.11), Eigen::Vector3d(0.03, -0.02, 0.14),
                                   Eigen::Vector3d(-0.04, 0.035, 0.09)}) {
    Eigen::Vector3d theta;
    ASSERT_TRUE(FalconKinematics::inverse(p, theta));
    Eigen::Matrix3d J, fd;
    ASSERT_TRUE(FalconKinematics::jacobian(p, theta, J));
    const double h = 1e-6;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d plus, minus;
      const Eigen::Vector3d dt = Eigen::Vector3d::Unit(k) * h;
      ASSERT_TRUE(FalconKinematics::forward(theta + dt, p, plus));
      ASSERT_TRUE(FalconKinematics::forward(theta - dt, p, minus));
      fd.col(k) = (plus - minus) / (2 * h);
    }
    EXPECT_LT((J - fd).cwiseAbs().maxCoeff(), 1e-7) << "at " << p.transpose() << "\n" << J << "\n" << fd;
  }
}

// --- packets ----------------------------------------------------------------------------------------

TEST(FalconPackets, HostPacketBytesAndRoundTrip) {
  HostPacket h;
  h.motor = {0x1234, -1, 0};
  h.flags = kHomingMode | kLedGreen;
  uint8_t b[kPacketSize];
  encode(h, b);
  // '<', nibbles least significant first + 0x41, flags, a zero nibble, '>'.
  const uint8_t expected[kPacketSize] = {'<', 'E', 'D', 'C', 'B', 'P', 'P', 'P',
                                         'P', 'A', 'A', 'A', 'A', 'D', 'A', '>'};
  EXPECT_EQ(std::vector<uint8_t>(b, b + 16), std::vector<uint8_t>(expected, expected + 16));
  PacketParser<HostPacket> parser;
  ASSERT_EQ(parser.feed(b, sizeof b), 1);
  EXPECT_EQ(parser.latest().motor, h.motor);
  EXPECT_EQ(parser.latest().flags, h.flags);
}

TEST(FalconPackets, DevicePacketsAreReassembledFromPiecesAndGarbage) {
  DevicePacket d;
  d.encoder = {-1234, 32767, -32768};
  d.buttons = kButtonCentre | kButtonPlus;
  d.homed = 0x5;
  uint8_t b[kPacketSize];
  encode(d, b);
  std::vector<uint8_t> stream = {0x00, 0x13, 'A', '>'};  // stray bytes before
  stream.insert(stream.end(), b, b + 7);                 // a packet cut short by the next one
  stream.insert(stream.end(), b, b + 16);
  stream.insert(stream.end(),
                {'<', 'A', 'Z', 'A', 'A', 'A', 'A', 'A', 'A', 'A', 'A', 'A', 'A', 'A', 'A', '>'});
  stream.insert(stream.end(), b, b + 16);
  PacketParser<DevicePacket> parser;
  int complete = 0;
  for (uint8_t byte : stream)  // one byte at a time: any split
    complete += parser.feed(&byte, 1);
  EXPECT_EQ(complete, 2);
  EXPECT_EQ(parser.malformed(), 2);  // the cut one and the one with 'Z' (not a nibble)
  EXPECT_EQ(parser.latest().encoder, d.encoder);
  EXPECT_EQ(parser.latest().buttons, d.buttons);
  EXPECT_EQ(parser.latest().homed, d.homed);
}

/// A transport that hands out given raw USB transfers.
class CannedTransport : public FtdiTransport {
 public:
  std::deque<std::vector<uint8_t>> transfers;
  std::string describe() const override { return "canned"; }
  void control(uint8_t, uint16_t) override {}
  void write(const uint8_t*, size_t) override {}
  size_t read(uint8_t* data, size_t capacity, int) override {
    if (transfers.empty()) return 0;
    const std::vector<uint8_t> t = transfers.front();
    transfers.pop_front();
    const size_t n = std::min(capacity, t.size());
    std::copy(t.begin(), t.begin() + n, data);
    return n;
  }
};

TEST(FalconPackets, TheTwoFtdiStatusBytesOfEveryUsbPacketAreStripped) {
  CannedTransport t;
  std::vector<uint8_t> raw;
  for (int packet = 0; packet < 3; ++packet) {
    raw.push_back(0x31);
    raw.push_back(0x60);
    for (int k = 0; k < (packet < 2 ? 62 : 10); ++k)
      raw.push_back(static_cast<uint8_t>(packet * 62 + k));
  }
  t.transfers.push_back(raw);
  t.transfers.push_back({0x31, 0x60});  // status alone: no data
  uint8_t data[256];
  ASSERT_EQ(readSerial(t, data, sizeof data, 1), 134u);
  for (size_t k = 0; k < 134; ++k)
    ASSERT_EQ(data[k], static_cast<uint8_t>(k));
  EXPECT_EQ(readSerial(t, data, sizeof data, 1), 0u);
}

// --- start-up, I/O and faults against the emulator ----------------------------------------------------

const std::vector<uint8_t> kDummyFirmware(500, 0xa5);  // nothing of Novint's: the emulator only echoes

/// Waits (generously: a loaded machine) until `done` holds.
template <class F>
bool waitFor(F done, double seconds = 20.0) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!done()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

struct Rig {
  FalconEmulator* emulator = nullptr;
  std::unique_ptr<FalconMaster> master;
  Rig(const FalconEmulator::Config& ec, const FalconMaster::Config& mc = {},
      const std::vector<uint8_t>& firmware = kDummyFirmware) {
    auto e = std::make_unique<FalconEmulator>(ec);
    emulator = e.get();
    master = std::make_unique<FalconMaster>(std::move(e), firmware, mc);
  }
};

TEST(FalconMaster, StartsUpLoadsTheFirmwareHomesAndReadsTheGripInTheCameraAxes) {
  FalconEmulator::Config ec;
  ec.home_after = 200;
  ec.homing_held = true;  // not homed until the test says so, however slow the machine
  Rig rig(ec);
  EXPECT_EQ(rig.emulator->firmwareBytes(), static_cast<long>(kDummyFirmware.size()));
  EXPECT_TRUE(rig.master->status().firmware_loaded);
  const SlaveView view;
  // Before homing: released, no force, the blue LED.
  rig.emulator->setHand(Eigen::Vector3d(0.01, 0.01, 0.10), kButtonCentre);
  ASSERT_TRUE(waitFor([&] { return rig.master->status().cycles > 20; }));
  EXPECT_FALSE(rig.master->read(0, view).enabled);
  EXPECT_EQ(rig.emulator->leds(), kLedBlue);
  EXPECT_EQ(rig.emulator->force().norm(), 0.0);
  rig.emulator->allowHoming();
  ASSERT_TRUE(waitFor([&] { return rig.master->status().homed; }));
  ASSERT_TRUE(waitFor([&] { return rig.master->read(0, view).enabled; }));
  // Grip 1 cm right, 1 cm up, 1 cm in from the centre (0, 0, 0.11) -> image right, image up, away.
  rig.emulator->setHand(Eigen::Vector3d(0.01, 0.01, 0.10), kButtonCentre);
  FalconMaster::Config mc;
  ASSERT_TRUE(waitFor([&] {
    const Eigen::Vector3d g = rig.emulator->grip() - mc.centre;
    const Eigen::Vector3d r = rig.master->read(0, view).position;
    // to the encoders' resolution (a count is about 0.1 mm at the grip)
    return (r - Eigen::Vector3d(g.x(), -g.y(), -g.z())).norm() < 3e-4 && g.norm() > 0.012;
  }));
  const MasterReading r = rig.master->read(0, view);
  EXPECT_GT(r.position.x(), 0.008);
  EXPECT_LT(r.position.y(), -0.008);
  EXPECT_GT(r.position.z(), 0.008);
  // The button released: released at once.
  rig.emulator->setHand(Eigen::Vector3d(0.01, 0.01, 0.10), kButtonPlus);
  ASSERT_TRUE(waitFor([&] { return !rig.master->read(0, view).enabled; }));
  EXPECT_EQ(rig.master->fault(), "");
  EXPECT_EQ(rig.master->status().malformed, 0);
}

TEST(FalconMaster, ARunningFirmwareIsNotReloadedAndAMissingOneNeedsTheFile) {
  FalconEmulator::Config ec;
  ec.firmware_running = true;
  Rig rig(ec, {}, {});
  EXPECT_EQ(rig.emulator->firmwareBytes(), 0);
  EXPECT_FALSE(rig.master->status().firmware_loaded);
  try {
    Rig fresh(FalconEmulator::Config(), {}, {});
    FAIL() << "started without firmware";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("set falcon.firmware"), std::string::npos) << e.what();
  }
}

TEST(FalconMaster, StartUpFaultsNameTheStep) {
  FalconEmulator::Config wrong;
  wrong.faults.wrong_handshake = true;
  try {
    Rig rig(wrong);
    FAIL();
  } catch (const FalconError& e) {
    EXPECT_NE(std::string(e.what()).find("did not answer the firmware handshake"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("00 0a 44 2c 0e"), std::string::npos) << e.what();
  }
  FalconEmulator::Config echo;
  echo.faults.corrupt_echo_at = 137;
  try {
    Rig rig(echo);
    FAIL();
  } catch (const FalconError& e) {
    EXPECT_NE(std::string(e.what()).find("firmware byte 137 echoed as ff, sent a5"), std::string::npos)
        << e.what();
  }
  echo.faults.corrupt_loads = 2;  // a device that takes the third try, as real ones sometimes need
  {
    Rig rig(echo);
    EXPECT_TRUE(rig.master->status().firmware_loaded);
    EXPECT_EQ(rig.emulator->firmwareBytes(), static_cast<long>(kDummyFirmware.size()));
  }
  FalconEmulator::Config no_zero;  // the reply without the leading 0x00 is as good
  no_zero.faults.leading_zero = false;
  Rig rig(no_zero);
  EXPECT_TRUE(rig.master->status().firmware_loaded);
}

TEST(FalconMaster, SplitPacketsAndGarbageAreSurvived) {
  FalconEmulator::Config ec;
  ec.firmware_running = true;
  ec.home_after = 50;
  ec.faults.split = 5;
  ec.faults.garbage_rate = 0.2;
  Rig rig(ec);
  rig.emulator->setHand(Eigen::Vector3d(-0.02, 0.015, 0.13), kButtonCentre);
  ASSERT_TRUE(waitFor([&] { return rig.master->status().packets > 500; }));
  const FalconMaster::Status s = rig.master->status();
  EXPECT_GT(s.malformed, 20);
  EXPECT_TRUE(s.homed);
  EXPECT_LT((s.position - rig.emulator->grip()).norm(), 2e-4);  // one encoder count is ~ 0.1 mm
  EXPECT_EQ(rig.master->fault(), "");
}

TEST(FalconMaster, UnpluggingOrASilentDeviceStopsItSafely) {
  FalconEmulator::Config ec;
  ec.firmware_running = true;
  ec.home_after = 10;
  {
    Rig rig(ec);
    rig.emulator->setHand(Eigen::Vector3d(0.02, 0, 0.11), kButtonCentre);
    ASSERT_TRUE(waitFor([&] { return rig.master->read(0, SlaveView()).enabled; }));
    rig.emulator->unplug();
    ASSERT_TRUE(waitFor([&] { return !rig.master->fault().empty(); }));
    EXPECT_NE(rig.master->fault().find("LIBUSB_ERROR_NO_DEVICE"), std::string::npos) << rig.master->fault();
    EXPECT_FALSE(rig.master->read(0, SlaveView()).enabled);
    EXPECT_EQ(rig.master->status().force.norm(), 0.0);
  }
  ec.faults.silent_after = 400;
  FalconMaster::Config mc;
  mc.watchdog_cycles = 50;
  Rig rig(ec, mc);
  rig.emulator->setHand(Eigen::Vector3d(0.02, 0, 0.11), kButtonCentre);  // the spring pulls: force on
  ASSERT_TRUE(waitFor([&] { return rig.emulator->maxForce() > 0.5; }));  // (it may have fallen silent since)
  ASSERT_TRUE(waitFor([&] { return !rig.master->fault().empty(); }));
  EXPECT_NE(rig.master->fault().find("no valid packet"), std::string::npos) << rig.master->fault();
  EXPECT_FALSE(rig.master->read(0, SlaveView()).enabled);
  EXPECT_EQ(rig.emulator->force().norm(), 0.0);  // the last packet it got carried no torque
}

// --- haptics --------------------------------------------------------------------------------------------

TEST(FalconHaptics, SpringCueLimitsAndRelease) {
  FalconHaptics h;
  h.spring = 60;
  h.cue_gain = 40;
  h.cue_deadband = 0.01;
  h.max_force = 4;
  h.max_force_rate = 200;
  const double dt = 0.001;
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  // Spring alone, reached through the rate limit (0.2 N per ms).
  Eigen::Vector3d f = zero;
  for (int k = 0; k < 100; ++k)
    f = h.force(Eigen::Vector3d(0.02, 0, 0), zero, true, f, dt);
  EXPECT_NEAR(f.x(), -1.2, 1e-12);
  EXPECT_NEAR(h.force(Eigen::Vector3d(0.02, 0, 0), zero, true, zero, dt).norm(), 0.2, 1e-12);
  // The cue: nothing inside the deadband, then k_c (|e| - e0) against e.
  EXPECT_TRUE(h.cue(Eigen::Vector3d(0.009, 0, 0)).isZero());
  EXPECT_NEAR(h.cue(Eigen::Vector3d(0, 0.05, 0)).y(), -40 * 0.04, 1e-12);
  // The sum clamped to max_force in its direction.
  for (int k = 0; k < 100; ++k)
    f = h.force(Eigen::Vector3d(0.05, 0, 0), Eigen::Vector3d(0.2, 0, 0), true, f, dt);
  EXPECT_NEAR(f.norm(), 4.0, 1e-12);
  EXPECT_LT(f.x(), 0);
  // Released: zero at once, not ramped.
  EXPECT_EQ(h.force(Eigen::Vector3d(0.05, 0, 0), Eigen::Vector3d(0.2, 0, 0), false, f, dt).norm(), 0.0);
}

TEST(FalconMaster, TheCueAndTheSpringReachTheGripWithinTheLimits) {
  FalconEmulator::Config ec;
  ec.firmware_running = true;
  ec.home_after = 10;
  FalconMaster::Config mc;
  mc.haptics.max_force = 2.5;
  mc.haptics.max_force_rate = 100;
  Rig rig(ec, mc);
  rig.emulator->setHand(Eigen::Vector3d(0.0, 0, 0.11), kButtonCentre);
  ASSERT_TRUE(waitFor([&] { return rig.master->read(0, SlaveView()).enabled; }));
  // The controller holds the tool back: the master asks for 0.1 m/s to the right (reading axes) that the TCP
  // does not make. The cue pushes the grip left (device x), clamped to 2.5 N.
  HapticCue cue;
  cue.velocity_error = Eigen::Vector3d(0.1, 0, 0);
  cue.held = true;
  ASSERT_TRUE(waitFor([&] {
    rig.master->feedback(cue);
    return rig.emulator->force().x() < -2.4;
  }));
  EXPECT_EQ(rig.emulator->leds(), kLedRed);
  EXPECT_GT(rig.master->status().cue_cycles, 0);
  EXPECT_LE(rig.emulator->maxForce(), 2.5 + 1e-3);
  // The rate limit as the device felt it (per packet: 100 N/s x 1 ms, with the grip's motion's share).
  EXPECT_LE(rig.emulator->maxForceStep(), 0.1 * 1.2);
  // Held without a velocity error worth a cue: still red; neither: green.
  HapticCue held;
  held.held = true;
  ASSERT_TRUE(waitFor([&] {
    rig.master->feedback(held);
    return rig.emulator->leds() == kLedRed && std::abs(rig.emulator->force().x()) < 0.5;
  }));
  ASSERT_TRUE(waitFor([&] {
    rig.master->feedback(HapticCue());
    return rig.emulator->leds() == kLedGreen;
  }));
  // No feedback for longer than cue_timeout_s: the cue stops, the spring remains.
  ASSERT_TRUE(waitFor([&] { return std::abs(rig.emulator->force().x()) < 0.5; }));
  // Dead-man released: zero force.
  rig.emulator->setHand(rig.emulator->grip(), 0);
  ASSERT_TRUE(waitFor([&] { return rig.emulator->force().norm() == 0.0; }));
}

TEST(MasterFactory, FalconNamesAndItsFirmwareFile) {
  EXPECT_NO_THROW(checkMasterDeviceName("falcon"));
  EXPECT_NO_THROW(checkMasterDeviceName("falcon:1"));
  EXPECT_THROW(checkMasterDeviceName("falcon:x"), std::invalid_argument);
  MasterOptions o;
  o.falcon_emulator = true;
  o.falcon_firmware =
      (std::filesystem::temp_directory_path() / ("clearview-firmware-" + std::to_string(getpid()) + ".bin"))
          .string();
  try {
    createMasterDevice("falcon", o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("falcon.firmware = " + o.falcon_firmware + ": cannot read"),
              std::string::npos)
        << e.what();
  }
  std::ofstream(o.falcon_firmware, std::ios::binary) << std::string(2000, 'x');  // a user's file (dummy)
  const auto master = createMasterDevice("falcon", o);
  EXPECT_EQ(master->name(), "falcon (emulated Falcon)");
  std::filesystem::remove(o.falcon_firmware);
}

}  // namespace
}  // namespace clearview
