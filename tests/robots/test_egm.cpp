// The ABB EGM driver without a robot: the codec against the wire layout, a bounded random-mutation fuzz of
// the datagram parser, and the fault matrix against a fake robot controller speaking EGM on 127.0.0.1.

#include "robots/dual_arm_model.h"
#include "robots/egm.pb.h"
#include "robots/egm_codec.h"
#include "robots/egm_robot.h"
#include "robots/fake_egm_controller.h"

#include "../common/test_data.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <thread>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

namespace clearview {
namespace {

const std::string kModel = test::yumiModelFile();

ArmVector ramp(double base) {
  ArmVector v;
  for (int j = 0; j < kArmDof; ++j)
    v[j] = base + 0.1 * j;
  return v;
}

TEST(EgmCodec, RobotMessagesCarryAxis7AsTheFirstExternalJointInDegrees) {
  EgmRobotMessage m;
  m.seqno = 41;
  m.time_ms = 1234;
  m.q = ramp(0.2);
  m.motors = EgmRobotMessage::Motors::on;
  m.egm = EgmRobotMessage::Egm::running;
  m.rapid = EgmRobotMessage::Rapid::running;
  const std::string bytes = encodeEgmRobot(m);
  abb::egm::EgmRobot raw;
  ASSERT_TRUE(raw.ParseFromString(bytes));
  ASSERT_EQ(raw.feedback().joints().joints_size(), 6);
  ASSERT_EQ(raw.feedback().externaljoints().joints_size(), 1);
  // Chain order is ABB axes 1 2 7 3 4 5 6: chain joint 2 (0-based) is axis 7, the external joint.
  EXPECT_NEAR(raw.feedback().externaljoints().joints(0), m.q[2] * 180 / M_PI, 1e-9);
  EXPECT_NEAR(raw.feedback().joints().joints(2), m.q[3] * 180 / M_PI, 1e-9);
  EXPECT_NEAR(raw.feedback().joints().joints(0), m.q[0] * 180 / M_PI, 1e-9);
  EgmRobotMessage back;
  std::string why;
  ASSERT_TRUE(decodeEgmRobot(bytes.data(), bytes.size(), back, &why)) << why;
  EXPECT_EQ(back.seqno, 41u);
  EXPECT_EQ(back.time_ms, 1234u);
  EXPECT_LT((back.q - m.q).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(back.egm, EgmRobotMessage::Egm::running);

  EgmSensorMessage s;
  s.seqno = 7;
  s.q_ref = ramp(-0.3);
  s.qd_ref = ramp(0.01);
  const std::string sb = encodeEgmSensor(s);
  abb::egm::EgmSensor rs;
  ASSERT_TRUE(rs.ParseFromString(sb));
  EXPECT_EQ(rs.header().mtype(), abb::egm::EgmHeader::MSGTYPE_CORRECTION);
  EXPECT_NEAR(rs.speedref().externaljoints().joints(0), s.qd_ref[2] * 180 / M_PI, 1e-9);
  EgmSensorMessage sback;
  ASSERT_TRUE(decodeEgmSensor(sb.data(), sb.size(), sback, &why)) << why;
  EXPECT_LT((sback.q_ref - s.q_ref).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((sback.qd_ref - s.qd_ref).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(EgmCodec, RobotWare7FieldsAndRobotWare6ForceAreTolerated) {
  EgmRobotMessage m;
  m.q = ramp(0.1);
  abb::egm::EgmRobot raw;
  ASSERT_TRUE(raw.ParseFromString(encodeEgmRobot(m)));
  raw.set_moveindex(3);
  raw.mutable_collisioninfo()->set_collsiontriggered(false);
  raw.mutable_rapidfromrobot()->add_dnum(1.5);
  raw.mutable_torqueref()->add_joints(0.2);
  raw.mutable_measuredforce()->set_fcactive(true);
  std::string bytes = raw.SerializeAsString();
  EgmRobotMessage back;
  std::string why;
  EXPECT_TRUE(decodeEgmRobot(bytes.data(), bytes.size(), back, &why)) << why;
  // RobotWare 6 (V1.1) sends measuredForce.force as field 1, repeated double: wire type 1 where this schema
  // has a bool. Field 9, length 9: tag 0x09 (field 1, fixed64) and 8 bytes.
  bytes += std::string("\x4a\x09\x09", 3) + std::string(8, '\0');
  EXPECT_TRUE(decodeEgmRobot(bytes.data(), bytes.size(), back, &why)) << why;
  EXPECT_LT((back.q - m.q).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(EgmCodec, RejectsWhatIsNotAUsableRobotMessage) {
  EgmRobotMessage back;
  std::string why;
  EXPECT_FALSE(decodeEgmRobot("garbage!", 8, back, &why));
  abb::egm::EgmRobot raw;
  raw.mutable_header()->set_seqno(1);
  for (int k = 0; k < 6; ++k)
    raw.mutable_feedback()->mutable_joints()->add_joints(1.0);
  std::string bytes = raw.SerializeAsString();
  EXPECT_FALSE(decodeEgmRobot(bytes.data(), bytes.size(), back, &why));  // no axis 7
  raw.mutable_feedback()->mutable_externaljoints()->add_joints(NAN);
  bytes = raw.SerializeAsString();
  EXPECT_FALSE(decodeEgmRobot(bytes.data(), bytes.size(), back, &why));
  EXPECT_NE(why.find("non-finite"), std::string::npos) << why;
}

// Bounded random-mutation fuzzing of the parser: bit flips, byte overwrites, insertions, truncations and
// pure noise, from valid seeds. Nothing may crash, and what is accepted is finite.
TEST(EgmCodec, FuzzedDatagramsNeverCrashTheParser) {
  std::mt19937 rng(2024);
  std::vector<std::string> seeds;
  for (int i = 0; i < 8; ++i) {
    EgmRobotMessage m;
    m.seqno = static_cast<uint32_t>(rng());
    m.q = ramp(0.05 * i);
    m.has_planned = i % 2 == 0;
    m.q_planned = ramp(-0.05 * i);
    seeds.push_back(encodeEgmRobot(m));
  }
  long accepted = 0, rejected = 0;
  for (int n = 0; n < 200000; ++n) {
    std::string d = seeds[rng() % seeds.size()];
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      switch (rng() % 5) {
        case 0:
          if (!d.empty()) d[rng() % d.size()] ^= static_cast<char>(1u << (rng() % 8));
          break;
        case 1:
          if (!d.empty()) d[rng() % d.size()] = static_cast<char>(rng());
          break;
        case 2:
          d.insert(d.begin() + static_cast<long>(rng() % (d.size() + 1)), static_cast<char>(rng()));
          break;
        case 3:
          d.resize(rng() % (d.size() + 1));
          break;
        default:
          d.assign(rng() % 600, '\0');
          for (char& c : d)
            c = static_cast<char>(rng());
      }
    }
    EgmRobotMessage m;
    if (decodeEgmRobot(d.data(), d.size(), m)) {
      ++accepted;
      ASSERT_TRUE(m.q.allFinite());
      ASSERT_TRUE(m.q_planned.allFinite());
    } else {
      ++rejected;
    }
  }
  std::printf("fuzz: 200000 mutated datagrams, %ld accepted (finite), %ld rejected\n", accepted, rejected);
  EXPECT_GT(rejected, 1000);
}

// --- the fault matrix --------------------------------------------------------------------------------------

struct Outcome;

struct Case {
  const char* name;
  FakeEgmFaults faults;
  enum Expect { tracks, faults_safely, either } expect;
  bool nan_command = false;                             ///< the controller sends a NaN command at 0.7 s
  std::function<void(const Outcome&)> check = nullptr;  ///< what else this case must show
  bool pin_ports = false;  ///< the driver hears only the stand-in's own ports (EgmConfig::robot_port_*)
};

const char* toString(Case::Expect e) {
  return e == Case::tracks ? "tracks" : e == Case::faults_safely ? "faults safely" : "either";
}

constexpr double kTrackingTolerance = 0.02;  ///< rad: "tracks" means within this of where the commands lead

struct Outcome {
  bool tracked = false, faulted = false;
  double tracking_error = 0, state_error = 0, velocity_error = 0, final_speed = 0;
  std::vector<Fault> faults;
  EgmChannelStats stats[2];
  FakeEgmChecks checks[2];
  long other_port_replies = 0;
  double starved_s = 0;  ///< the longest a thread of the test waited beyond its 2 ms sleep (StarvationProbe)
  long sum(long EgmChannelStats::*field) const { return stats[0].*field + stats[1].*field; }
};

/// s: a thread of the test this late means the machine starved the process (the driver's and the stand-in's
/// threads among them) for five command ticks: a case meant to track may then have met the watchdog by no
/// fault of the driver's (CI shares its 2 cores), and is run again.
constexpr double kStarved = 0.02;

/// Watches for the machine starving the process: a thread that sleeps 2 ms at a time and records the longest
/// it waited beyond that, from construction to stop().
class StarvationProbe {
 public:
  StarvationProbe()
      : thread_([this] {
          auto last = std::chrono::steady_clock::now();
          while (!stop_) {
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
            const auto now = std::chrono::steady_clock::now();
            worst_ = std::max(worst_.load(), std::chrono::duration<double>(now - last).count() - 0.002);
            last = now;
          }
        }) {}
  ~StarvationProbe() { stop(); }
  double stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    return worst_;
  }

 private:
  std::atomic<bool> stop_{false};
  std::atomic<double> worst_{0.0};
  std::thread thread_;
};

Outcome runCase(const Case& c, int port) {
  DualArmModel model = DualArmModel::load(kModel);
  JointVector q0;
  q0.head<kArmDof>() << 0.263, -0.230, 0.010, -0.035, -0.530, 1.420, 0.969;
  q0.tail<kArmDof>() << -1.148, -0.736, 1.295, -0.182, 1.150, 1.272, 1.045;
  FakeEgmController::Config fc;
  fc.port_left = port;
  fc.port_right = port + 1;
  fc.faults = c.faults;
  fc.seed = static_cast<unsigned>(port);
  fc.setRobot(model, q0);
  EgmConfig ec;
  ec.port_left = port;
  ec.port_right = port + 1;
  // 100 ms rather than the default 50: a loaded test machine must not trip it in the cases meant to track;
  // the silent robot (300 ms) still does.
  ec.watchdog = 0.1;
  StarvationProbe probe;
  FakeEgmController robot(fc);  // its first datagrams may find no one listening, as with a real robot
  if (c.pin_ports) {
    ec.robot_port_left = robot.localPort(ArmSide::left);
    ec.robot_port_right = robot.localPort(ArmSide::right);
  }
  EgmRobot driver(model, ec);

  // Wait for both sessions, then command a smooth motion for 1.5 s, integrating where it should lead.
  const auto t0 = std::chrono::steady_clock::now();
  while (!driver.connected() && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(2))
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  Outcome out;
  const JointVector start = driver.state().q;
  JointVector expected = start;
  const double dt = 0.004;
  const auto begin = std::chrono::steady_clock::now();
  for (int k = 0; k < 375; ++k) {
    std::this_thread::sleep_until(begin + std::chrono::microseconds(4000 * k));
    const double t = k * dt;
    JointCommand cmd;
    for (int j = 0; j < kDof; ++j)
      cmd.velocity[j] = 0.15 * std::sin(2 * M_PI * 0.5 * t + j) * std::min(1.0, t / 0.2);  // eased in
    if (c.nan_command && k == 175) cmd.velocity[3] = NAN;
    driver.send(cmd);
    if (std::isfinite(cmd.velocity[3])) expected += cmd.velocity * dt;
    for (auto& f : driver.takeFaults())
      out.faults.push_back(f);
    if (k >= 250 && out.faults.empty()) {  // the last 0.5 s: the robot where the commands lead
      JointVector actual, speed;
      for (ArmSide side : {ArmSide::left, ArmSide::right}) {
        actual.segment<kArmDof>(offsetOf(model.roleOf(side))) = robot.position(side);
        speed.segment<kArmDof>(offsetOf(model.roleOf(side))) = robot.speed(side);
      }
      const RobotState measured = driver.state();
      out.tracking_error = std::max(out.tracking_error, (actual - expected).cwiseAbs().maxCoeff());
      out.state_error = std::max(out.state_error, (measured.q - actual).cwiseAbs().maxCoeff());
      out.velocity_error = std::max(out.velocity_error, (measured.qd - speed).cwiseAbs().maxCoeff());
    }
  }
  // The operator stops (Ctrl-C, e-stop): the driver ramps every arm to rest within the limits.
  driver.stop();
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  for (auto& f : driver.takeFaults())
    out.faults.push_back(f);
  out.faulted = !out.faults.empty();
  out.tracked =
      !out.faulted && out.tracking_error < kTrackingTolerance && out.state_error < kTrackingTolerance;
  EXPECT_TRUE(driver.stopped()) << c.name;
  out.final_speed = std::max(robot.speed(ArmSide::left).cwiseAbs().maxCoeff(),
                             robot.speed(ArmSide::right).cwiseAbs().maxCoeff());
  for (int s = 0; s < 2; ++s) {
    out.stats[s] = driver.stats(static_cast<ArmSide>(s));
    out.checks[s] = robot.checks(static_cast<ArmSide>(s));
  }
  out.other_port_replies = robot.repliesToOtherPort();
  out.starved_s = probe.stop();
  return out;
}

TEST(EgmDriver, ItsPortsAreItsOwn) {
  // No SO_REUSEADDR: a port another process holds is a clear error at start, and while the driver runs no
  // other socket can bind its ports and read the robot's datagrams (issue 13: one did, as uid nobody).
  const DualArmModel model = DualArmModel::load(kModel);
  auto udp = [](int port) {
    const int fd = socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_ANY);
    a.sin_port = htons(static_cast<uint16_t>(port));
    const int yes = 1;  // what an intruder would set
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    const bool bound = bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    return std::make_pair(fd, bound);
  };
  EgmConfig ec;
  ec.port_left = 28911;
  ec.port_right = 28912;
  {
    const auto [fd, bound] = udp(ec.port_right);
    ASSERT_TRUE(bound);
    try {
      EgmRobot driver(model, ec);
      ADD_FAILURE() << "started on a port another socket holds";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("cannot listen on 0.0.0.0:28912 (right arm)"), std::string::npos)
          << e.what();
    }
    close(fd);
  }
  EgmRobot driver(model, ec);
  for (const int port : {ec.port_left, ec.port_right}) {
    const auto [fd, bound] = udp(port);
    EXPECT_FALSE(bound) << "port " << port << " taken while the driver runs";
    close(fd);
  }
}

FakeEgmFaults faults(const std::function<void(FakeEgmFaults&)>& set) {
  FakeEgmFaults f;
  set(f);
  return f;
}

constexpr double kVelocityTolerance = 0.05;  ///< rad/s: the measured velocity, against the robot's own

/// Runs each case against its own pair of ports from `port` on, prints a row per case (its expected and
/// actual outcome and the driver's counters) and checks what holds whatever happens.
void runMatrix(const std::vector<Case>& cases, int port) {
  std::printf("\n%-30s %-13s %-14s %8s %8s %8s %5s %5s %5s %5s %5s %5s %5s %5s %6s  %s\n", "case", "expected",
              "outcome", "track", "state", "v err", "stale", "malf", "forgn", "pend", "ahead", "impl", "sess",
              "other", "v stop", "first fault");
  for (const Case& c : cases) {
    Outcome o = runCase(c, port);
    port += 2;
    // A case meant to track that did not while the machine starved the test is run again, twice at most: a
    // fault of the driver's shows again, a busy scheduler's does not.
    for (int again = 0; again < 2 && c.expect == Case::tracks && !o.tracked && o.starved_s > kStarved;
         ++again) {
      std::printf("%-30s run again: the test's threads waited %.0f ms (a starved machine)\n", c.name,
                  o.starved_s * 1e3);
      o = runCase(c, port);
      port += 2;
    }
    const char* outcome = o.tracked                           ? "tracks"
                          : o.faulted && o.final_speed < 0.02 ? "faulted safely"
                                                              : "FAILED";
    std::printf("%-30s %-13s %-14s %8.4f %8.4f %8.4f %5ld %5ld %5ld %5ld %5ld %5ld %5ld %5ld %6.3f  %s\n",
                c.name, toString(c.expect), outcome, o.tracking_error, o.state_error, o.velocity_error,
                o.sum(&EgmChannelStats::stale), o.sum(&EgmChannelStats::malformed),
                o.sum(&EgmChannelStats::foreign), o.sum(&EgmChannelStats::pending),
                o.sum(&EgmChannelStats::ahead), o.sum(&EgmChannelStats::implausible),
                o.sum(&EgmChannelStats::restarts), o.other_port_replies, o.final_speed,
                o.faults.empty() ? "-" : o.faults.front().describe().c_str());
    // Whatever happened, the robot never got a NaN, an out-of-limit value or a jump of position or speed,
    // nothing went to a port but the session's, and stop() (or the fault) brought its speed reference to
    // zero: it settles on its position reference (EGM's P gain).
    EXPECT_LT(o.final_speed, 0.02) << c.name;
    EXPECT_EQ(o.other_port_replies, 0) << c.name;
    for (int s = 0; s < 2; ++s) {
      EXPECT_EQ(o.checks[s].last_speed_ref, 0.0) << c.name;
      EXPECT_GT(o.checks[s].references, 100) << c.name;
      EXPECT_EQ(o.checks[s].non_finite, 0) << c.name;
      EXPECT_EQ(o.checks[s].beyond_limits, 0) << c.name;
      EXPECT_EQ(o.checks[s].jumps, 0) << c.name;
      EXPECT_EQ(o.checks[s].position_jumps, 0) << c.name;
    }
    switch (c.expect) {
      case Case::tracks:
        EXPECT_TRUE(o.tracked) << c.name << ": tracking error " << o.tracking_error << " rad, state error "
                               << o.state_error << " rad, " << o.faults.size() << " faults";
        EXPECT_LT(o.velocity_error, kVelocityTolerance) << c.name;
        break;
      case Case::faults_safely:
        EXPECT_TRUE(o.faulted) << c.name;
        break;
      case Case::either:
        EXPECT_TRUE(o.tracked || o.faulted) << c.name;
        break;
    }
    if (c.check) c.check(o);
  }
}

TEST(EgmDriver, FaultMatrixAgainstAFakeRobotController) {
  const std::vector<Case> cases = {
      {"nominal", FakeEgmFaults(), Case::tracks},
      {"loss 10 %", faults([](FakeEgmFaults& f) { f.loss = 0.1; }), Case::tracks},
      // Half the datagrams lost both ways: tracking holds (the references move on by the time elapsed), or a
      // run of 12 losses trips the watchdog.
      {"loss 50 %", faults([](FakeEgmFaults& f) { f.loss = 0.5; }), Case::either},
      {"delay 10 ms + jitter 5 ms", faults([](FakeEgmFaults& f) { f.delay_ms = 10, f.jitter_ms = 5; }),
       Case::tracks},
      {"reordering 20 %", faults([](FakeEgmFaults& f) { f.reorder = 0.2; }), Case::tracks},
      {"duplicates 20 %", faults([](FakeEgmFaults& f) { f.duplicate = 0.2; }), Case::tracks},
      {"session restart at 0.7 s", faults([](FakeEgmFaults& f) { f.restart_at = 0.7; }), Case::tracks, false,
       [](const Outcome& o) { EXPECT_EQ(o.sum(&EgmChannelStats::restarts), 4); }},
      {"restart, same port, 0.7 s",
       faults([](FakeEgmFaults& f) { f.restart_at = 0.7, f.restart_same_port = true; }), Case::tracks, false,
       [](const Outcome& o) { EXPECT_EQ(o.sum(&EgmChannelStats::restarts), 4); }},
      {"truncated 10 %", faults([](FakeEgmFaults& f) { f.truncated = 0.1; }), Case::tracks},
      {"garbage 10 %", faults([](FakeEgmFaults& f) { f.garbage = 0.1; }), Case::tracks},
      {"other port 10 %", faults([](FakeEgmFaults& f) { f.foreign = 0.1; }), Case::tracks, false,
       [](const Outcome& o) { EXPECT_EQ(o.sum(&EgmChannelStats::restarts), 2); }},
      {"robot silent 0.7-1.0 s", faults([](FakeEgmFaults& f) { f.silence_from = 0.7, f.silence_to = 1.0; }),
       Case::faults_safely},
      {"NaN command at 0.7 s", FakeEgmFaults(), Case::faults_safely, true},
      // The robot's time stamps jitter, its samples do not: the measured velocity must not (issue 13: the
      // stamps' 1 ms steps made it 8.8 rad/s in the closed loop).
      {"time stamps jitter +-2 ms", faults([](FakeEgmFaults& f) { f.stamp_jitter_ms = 2; }), Case::tracks},
  };
  runMatrix(cases, 26511);
}

// Issue 13's attacks from the robot's own address, at 0.7 s of the motion: one datagram never steers,
// ends or steals the session; a sustained attack stops the robot safely, with the reason.
TEST(EgmDriver, AttacksFromTheRobotsAddress) {
  auto attack = [](EgmAttack a) {
    return faults([a](FakeEgmFaults& f) { f.attack = a, f.attack_at = 0.7; });
  };
  auto oneSession = [](const Outcome& o) { EXPECT_EQ(o.sum(&EgmChannelStats::restarts), 2); };
  const std::vector<Case> cases = {
      {"one sample axis 1 at +90 deg", attack(EgmAttack::jump), Case::tracks, false,
       [&](const Outcome& o) {
         oneSession(o);
         EXPECT_EQ(o.sum(&EgmChannelStats::implausible), 2);
       }},
      {"one sample axis 1 at 1e30 deg", attack(EgmAttack::huge_jump), Case::tracks, false,
       [&](const Outcome& o) {
         oneSession(o);
         EXPECT_EQ(o.sum(&EgmChannelStats::implausible), 2);
       }},
      {"seqno 0 from another port", attack(EgmAttack::steal), Case::tracks, false, oneSession},
      {"seqno 0xFFFFFFF0", attack(EgmAttack::seqno_jump), Case::tracks, false, oneSession},
      {"flood 7.5 kHz for 0.25 s", attack(EgmAttack::flood), Case::tracks, false,
       [&](const Outcome& o) {
         oneSession(o);
         EXPECT_GT(o.sum(&EgmChannelStats::ahead), 3000);  // 2 x 1875 sent, a window's worth accepted
       }},
      {"axis 1 at +90 deg from 0.7 s", attack(EgmAttack::jumps), Case::faults_safely, false,
       [](const Outcome& o) {
         ASSERT_FALSE(o.faults.empty());
         EXPECT_NE(o.faults.front().detail.find("implausible samples in a row"), std::string::npos)
             << o.faults.front().detail;
       }},
  };
  runMatrix(cases, 27511);
}

// With the robot's ports pinned, datagrams from any other port are foreign: never a session candidate.
TEST(EgmDriver, APinnedRobotPortIsTheOnlyOneHeard) {
  const std::vector<Case> cases = {
      {"pinned: steal + other port",
       faults([](FakeEgmFaults& f) { f.attack = EgmAttack::steal, f.attack_at = 0.7, f.foreign = 0.1; }),
       Case::tracks, false,
       [](const Outcome& o) {
         EXPECT_EQ(o.sum(&EgmChannelStats::restarts), 2);
         EXPECT_EQ(o.sum(&EgmChannelStats::pending), 0);
         EXPECT_GT(o.sum(&EgmChannelStats::foreign), 20);
       },
       true},
  };
  runMatrix(cases, 27611);
}

}  // namespace
}  // namespace clearview
