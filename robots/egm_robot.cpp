#include "robots/egm_robot.h"

#include "robots/egm_codec.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace clearview {
namespace {

using Clock = std::chrono::steady_clock;

double seconds(Clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

in_addr parseAddress(const std::string& host, const char* what) {
  in_addr a{};
  if (inet_pton(AF_INET, host.c_str(), &a) != 1)
    throw std::runtime_error(std::string("EGM: ") + what + " '" + host + "' is not an IPv4 address");
  return a;
}

}  // namespace

struct EgmRobot::Impl {
  EgmConfig config;
  in_addr robot_addr{};
  struct Channel {
    ArmSide side = ArmSide::left;
    ArmRole role = ArmRole::camera;
    int port = 0;
    int fd = -1;
    ArmVector lower, upper, vmax, amax;
    bool have_peer = false;
    sockaddr_in peer{};
    bool have_seqno = false;
    uint32_t last_seqno = 0, last_tm = 0, out_seqno = 0;
    Clock::time_point last_rx{}, last_tx{};
    bool have_feedback = false;
    ArmVector q = ArmVector::Zero(), qd = ArmVector::Zero();
    ArmVector q_ref = ArmVector::Zero(), v_ref = ArmVector::Zero();
    bool tripped = false;  ///< the watchdog fired and no datagram came since
    EgmChannelStats stats;
  };
  std::array<Channel, 2> channels;  ///< by ArmSide
  mutable std::mutex mutex;
  JointVector command = JointVector::Zero();  ///< QP layout, rad/s
  bool latched = false;                       ///< faulted or stopped: ramp to zero, ignore commands
  std::vector<Fault> faults;
  Clock::time_point start = Clock::now();
  std::atomic<bool> running{true};
  std::thread thread;

  double now() const { return seconds(Clock::now() - start); }

  void fault(FaultKind kind, const Channel& c, const std::string& detail) {
    Fault f;
    f.time = now();
    f.kind = kind;
    f.role = c.role;
    f.detail =
        std::string("EGM ") + toString(c.side) + " arm (port " + std::to_string(c.port) + "): " + detail;
    faults.push_back(f);
    latched = true;
  }

  /// The next reference of a channel, within every limit; see the header's safety list. `steps` robot
  /// periods have passed since the last one (datagrams lost in between): the position reference moves on
  /// by that time, the velocity reference by at most one step's acceleration (no jump in any message).
  void nextReference(Channel& c, int steps = 1) {
    const double dt = config.period;
    const ArmVector target = latched || !c.have_feedback
                                 ? ArmVector::Zero()
                                 : ArmVector(command.segment<kArmDof>(offsetOf(c.role)));
    for (int j = 0; j < kArmDof; ++j) {
      double goal = std::clamp(target[j], -c.vmax[j], c.vmax[j]);
      // Brake in time for the position limits (with the margin): v^2 / 2a is the stopping distance.
      const double stop = c.v_ref[j] * std::abs(c.v_ref[j]) / (2 * c.amax[j]);
      if ((c.v_ref[j] > 0 && c.q_ref[j] + stop >= c.upper[j] - config.limit_margin) ||
          (c.v_ref[j] < 0 && c.q_ref[j] + stop <= c.lower[j] + config.limit_margin))
        goal = 0.0;
      const double dv = c.amax[j] * dt;
      c.v_ref[j] = std::clamp(c.v_ref[j] + std::clamp(goal - c.v_ref[j], -dv, dv), -c.vmax[j], c.vmax[j]);
      double q = c.q_ref[j] + c.v_ref[j] * dt * steps;
      q = std::clamp(q, c.q[j] - config.max_lead, c.q[j] + config.max_lead);  // no jumps ahead of the robot
      c.q_ref[j] = std::clamp(q, c.lower[j], c.upper[j]);
    }
    if (!c.q_ref.allFinite() || !c.v_ref.allFinite()) {  // cannot happen with finite inputs; never send it
      c.q_ref = c.q;
      c.v_ref.setZero();
      fault(FaultKind::invalid_command, c, "non-finite reference replaced by a hold");
    }
  }

  void reply(Channel& c, int steps = 1) {
    nextReference(c, steps);
    EgmSensorMessage s;
    s.seqno = c.out_seqno++;
    s.time_ms = static_cast<uint32_t>(now() * 1000);
    s.q_ref = c.q_ref;
    s.qd_ref = c.v_ref;
    const std::string bytes = encodeEgmSensor(s);
    if (sendto(c.fd, bytes.data(), bytes.size(), 0, reinterpret_cast<const sockaddr*>(&c.peer),
               sizeof c.peer) == static_cast<ssize_t>(bytes.size()))
      ++c.stats.replies;
    c.last_tx = Clock::now();
  }

  void receive(Channel& c) {
    std::array<char, 2048> buffer;
    for (;;) {  // drain the socket: the newest datagrams matter
      sockaddr_in from{};
      socklen_t len = sizeof from;
      const ssize_t n =
          recvfrom(c.fd, buffer.data(), buffer.size(), 0, reinterpret_cast<sockaddr*>(&from), &len);
      if (n < 0) return;  // EAGAIN: drained
      std::lock_guard<std::mutex> lock(mutex);
      if (from.sin_addr.s_addr != robot_addr.s_addr) {
        ++c.stats.foreign;
        continue;
      }
      EgmRobotMessage m;
      if (static_cast<size_t>(n) >= buffer.size() ||
          !decodeEgmRobot(buffer.data(), static_cast<size_t>(n), m)) {
        ++c.stats.malformed;
        continue;
      }
      const bool same_port = c.have_peer && from.sin_port == c.peer.sin_port;
      // Sequence number 0 starts a session, unless it is a late copy of this session's first datagram
      // (reordered or duplicated: same port, the session barely begun).
      const bool new_session = !c.have_seqno || (m.seqno == 0 && !(same_port && c.last_seqno < 10));
      if (!new_session && !same_port) {  // within a session only the session's endpoint speaks
        ++c.stats.foreign;
        continue;
      }
      if (!new_session && m.seqno <= c.last_seqno) {
        ++c.stats.stale;
        continue;
      }
      const Clock::time_point t = Clock::now();
      if (new_session) {
        ++c.stats.restarts;
        c.peer = from;
        c.have_peer = true;
        c.q = m.q;
        c.qd.setZero();
        c.q_ref = m.q;  // resynchronise: start from where the robot is, at rest
        c.v_ref.setZero();
        c.out_seqno = 0;
      } else {
        const uint32_t dms = m.time_ms - c.last_tm;
        const double dt = dms > 0 && dms < 100 ? dms * 1e-3 : config.period;
        c.qd = (1 - config.velocity_filter) * c.qd + config.velocity_filter * (m.q - c.q) / dt;
        c.q = m.q;
      }
      const int steps =
          new_session ? 1 : static_cast<int>(std::clamp<uint32_t>(m.seqno - c.last_seqno, 1, 5));
      c.have_seqno = true;
      c.last_seqno = m.seqno;
      c.last_tm = m.time_ms;
      c.last_rx = t;
      c.tripped = false;
      c.have_feedback = true;
      ++c.stats.received;
      if (m.motors == EgmRobotMessage::Motors::off || m.egm == EgmRobotMessage::Egm::error) {
        if (!latched) fault(FaultKind::communication, c, "the robot reports motors off or an EGM error");
      } else if (m.egm == EgmRobotMessage::Egm::stopped) {
        c.q_ref = c.q;  // EGM stopped: the robot ignores references; restart from where it stands
        c.v_ref.setZero();
      }
      reply(c, steps);
    }
  }

  void watch() {
    std::lock_guard<std::mutex> lock(mutex);
    const Clock::time_point t = Clock::now();
    for (Channel& c : channels) {
      if (!c.have_peer) continue;
      if (!c.tripped && seconds(t - c.last_rx) > config.watchdog) {
        c.tripped = true;
        ++c.stats.watchdog_trips;
        fault(FaultKind::communication, c,
              "no datagram for " + std::to_string(static_cast<int>(1000 * config.watchdog)) + " ms");
      }
      // A silent robot still gets the ramp to zero, on our own clock, at its last address.
      if (c.tripped && c.v_ref.cwiseAbs().maxCoeff() > 0 && seconds(t - c.last_tx) >= config.period) {
        reply(c);
      }
    }
  }

  void run() {
    pollfd fds[2] = {{channels[0].fd, POLLIN, 0}, {channels[1].fd, POLLIN, 0}};
    while (running.load()) {
      const int r = poll(fds, 2, 1);
      if (r > 0)
        for (int i = 0; i < 2; ++i)
          if (fds[i].revents & POLLIN) receive(channels[i]);
      watch();
    }
  }
};

EgmRobot::EgmRobot(const DualArmModel& model, const EgmConfig& config) : impl_(std::make_unique<Impl>()) {
  Impl& im = *impl_;
  im.config = config;
  im.robot_addr = parseAddress(config.robot_host, "robot host");
  const in_addr bind_addr = parseAddress(config.bind_host, "bind host");
  for (ArmSide side : {ArmSide::left, ArmSide::right}) {
    Impl::Channel& c = im.channels[static_cast<int>(side)];
    c.side = side;
    c.role = model.roleOf(side);
    c.port = side == ArmSide::left ? config.port_left : config.port_right;
    const int off = offsetOf(c.role);
    c.lower = model.lowerLimits().segment<kArmDof>(off);
    c.upper = model.upperLimits().segment<kArmDof>(off);
    c.vmax = model.velocityLimits().segment<kArmDof>(off);
    c.amax = model.accelerationLimits().segment<kArmDof>(off);
    c.fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (c.fd < 0) throw std::runtime_error(std::string("EGM: socket: ") + std::strerror(errno));
    // No SO_REUSEADDR (or SO_REUSEPORT): with it another local process could bind the same port and read
    // the robot's datagrams; without it a port already taken is an error here (UDP has no TIME_WAIT to
    // wait out).
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr = bind_addr;
    a.sin_port = htons(static_cast<uint16_t>(c.port));
    if (bind(c.fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      const std::string why = std::strerror(errno);
      for (auto& o : im.channels)
        if (o.fd >= 0) close(o.fd);
      throw std::runtime_error("EGM: cannot listen on " + config.bind_host + ":" + std::to_string(c.port) +
                               " (" + toString(side) + " arm): " + why);
    }
    fcntl(c.fd, F_SETFL, fcntl(c.fd, F_GETFL) | O_NONBLOCK);
  }
  im.thread = std::thread([&im] { im.run(); });
}

EgmRobot::~EgmRobot() {
  impl_->running = false;
  impl_->thread.join();
  for (auto& c : impl_->channels)
    close(c.fd);
}

RobotState EgmRobot::state() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  RobotState s;
  s.time = impl_->now();
  for (const auto& c : impl_->channels) {
    s.q.segment<kArmDof>(offsetOf(c.role)) = c.q;
    s.qd.segment<kArmDof>(offsetOf(c.role)) = c.qd;
  }
  return s;
}

void EgmRobot::send(const JointCommand& command) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (!command.velocity.allFinite()) {
    if (!impl_->latched) {  // the fault names the joint, not a channel: the command is for both arms
      int j = 0;
      while (std::isfinite(command.velocity[j]))
        ++j;
      Fault f;
      f.time = impl_->now();
      f.kind = FaultKind::invalid_command;
      f.role = j < kArmDof ? ArmRole::camera : ArmRole::tool;
      f.joint = j % kArmDof;
      f.value = command.velocity[j];
      f.detail = "EGM: non-finite velocity command";
      impl_->faults.push_back(f);
      impl_->latched = true;
    }
    return;
  }
  impl_->command = command.velocity;
}

std::vector<Fault> EgmRobot::takeFaults() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::vector<Fault> out;
  out.swap(impl_->faults);
  return out;
}

bool EgmRobot::connected() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  for (const auto& c : impl_->channels)
    if (!c.have_feedback || c.tripped) return false;
  return true;
}

bool EgmRobot::stopped() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->latched;
}

void EgmRobot::stop() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->latched = true;
}

void EgmRobot::rearm() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->latched = false;
  impl_->command.setZero();
  for (auto& c : impl_->channels) {
    c.q_ref = c.q;
    c.v_ref.setZero();
  }
}

EgmChannelStats EgmRobot::stats(ArmSide side) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->channels[static_cast<int>(side)].stats;
}

}  // namespace clearview
