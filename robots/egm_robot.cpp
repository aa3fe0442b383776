#include "robots/egm_robot.h"

#include "robots/egm_codec.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace clearview {
namespace {

using Clock = std::chrono::steady_clock;

double seconds(Clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

/// Reads one datagram and when it arrived: the kernel's receive time stamp (SO_TIMESTAMPNS, on the
/// real-time clock) carried over to the steady clock, so that a driver thread the scheduler delays still
/// sees the datagrams' true spacing (the session checks measure silence and clock offsets with it).
ssize_t receiveOne(int fd, std::array<char, 2048>& buffer, sockaddr_in& from, Clock::time_point& when) {
  iovec io{buffer.data(), buffer.size()};
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
  msghdr msg{};
  msg.msg_name = &from;
  msg.msg_namelen = sizeof from;
  msg.msg_iov = &io;
  msg.msg_iovlen = 1;
  msg.msg_control = control;
  msg.msg_controllen = sizeof control;
  const ssize_t n = recvmsg(fd, &msg, 0);
  when = Clock::now();
  if (n < 0) return n;
  for (cmsghdr* h = CMSG_FIRSTHDR(&msg); h; h = CMSG_NXTHDR(&msg, h)) {
    if (h->cmsg_level != SOL_SOCKET || h->cmsg_type != SCM_TIMESTAMPNS) continue;
    timespec stamp;
    std::memcpy(&stamp, CMSG_DATA(h), sizeof stamp);
    const auto arrived =
        std::chrono::system_clock::time_point(std::chrono::duration_cast<std::chrono::system_clock::duration>(
            std::chrono::seconds(stamp.tv_sec) + std::chrono::nanoseconds(stamp.tv_nsec)));
    // Its age, within 0..1 s (a real-time clock step must not move datagrams into the future or far past).
    const auto age = std::clamp<std::chrono::system_clock::duration>(
        std::chrono::system_clock::now() - arrived, std::chrono::system_clock::duration::zero(),
        std::chrono::seconds(1));
    when -= std::chrono::duration_cast<Clock::duration>(age);
  }
  return n;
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
  /// One endpoint's run of datagrams: the session's, or a candidate for a new session.
  struct Sequence {
    sockaddr_in peer{};
    uint32_t last_seqno = 0, last_tm = 0;
    int64_t index = 0;     ///< sequence numbers since the first datagram (unwrapped)
    Clock::time_point t0;  ///< arrival of the first datagram
    double lead = 0;       ///< estimate of the largest `index - elapsed periods` of undelayed datagrams
    /// The robot's time stamps as a clock: stamp(index) = stamp_ref + (index - index_ref) period + bias.
    uint32_t stamp_ref = 0;
    int64_t index_ref = 0;
    double stamp_bias = 0;  ///< ms
    int count = 0;          ///< datagrams in the run
    ArmVector q = ArmVector::Zero();
    EgmRobotMessage last;  ///< the newest datagram of the run
  };
  struct Channel {
    ArmSide side = ArmSide::left;
    ArmRole role = ArmRole::camera;
    int port = 0;
    int fd = -1;
    uint16_t pinned_port = 0;  ///< network order; 0: not pinned
    ArmVector lower, upper, vmax, amax;
    bool have_session = false, have_candidate = false;
    Sequence session, candidate;
    uint32_t out_seqno = 0;  ///< periods of the reference since the session began
    Clock::time_point last_rx{}, last_alive{}, last_tx{};
    ArmVector q = ArmVector::Zero(), qd = ArmVector::Zero();
    ArmVector q_ref = ArmVector::Zero(), v_ref = ArmVector::Zero();
    bool tripped = false;  ///< the watchdog fired and no datagram was accepted since
    int rejections = 0;    ///< implausible samples in a row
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
  /// by that time, the velocity reference by at most that time's acceleration (no jump in any message).
  void nextReference(Channel& c, int steps) {
    const double dt = config.period;
    const ArmVector target = latched || !c.have_session
                                 ? ArmVector::Zero()
                                 : ArmVector(command.segment<kArmDof>(offsetOf(c.role)));
    for (int j = 0; j < kArmDof; ++j) {
      double goal = std::clamp(target[j], -c.vmax[j], c.vmax[j]);
      // Brake in time for the position limits (with the margin): v^2 / 2a is the stopping distance.
      const double stop = c.v_ref[j] * std::abs(c.v_ref[j]) / (2 * c.amax[j]);
      if ((c.v_ref[j] > 0 && c.q_ref[j] + stop >= c.upper[j] - config.limit_margin) ||
          (c.v_ref[j] < 0 && c.q_ref[j] + stop <= c.lower[j] + config.limit_margin))
        goal = 0.0;
      const double dv = c.amax[j] * dt * steps;
      c.v_ref[j] = std::clamp(c.v_ref[j] + std::clamp(goal - c.v_ref[j], -dv, dv), -c.vmax[j], c.vmax[j]);
      // Within max_lead of the robot (no running away from a robot that lags), but a reference outside that
      // band is brought back at no more than the speed limit: a reference never jumps, whatever the
      // feedback did. After a fault the references ramp to rest on their own, whatever the feedback says.
      const double reach = c.vmax[j] * dt * steps;
      double q = c.q_ref[j] + c.v_ref[j] * dt * steps;
      if (!latched)
        q = std::clamp(q, std::min(c.q[j] - config.max_lead, c.q_ref[j] + reach),
                       std::max(c.q[j] + config.max_lead, c.q_ref[j] - reach));
      c.q_ref[j] = std::clamp(q, c.lower[j], c.upper[j]);
    }
    if (!c.q_ref.allFinite() || !c.v_ref.allFinite()) {  // cannot happen with finite inputs; never send it
      c.q_ref = c.q.cwiseMax(c.lower).cwiseMin(c.upper);
      c.v_ref.setZero();
      fault(FaultKind::invalid_command, c, "non-finite reference replaced by a hold");
    }
  }

  /// Sends the next reference, `steps` periods on; a session's first reply (steps 0) is its start.
  void reply(Channel& c, int steps) {
    if (steps > 0) {
      nextReference(c, steps);
      c.out_seqno += static_cast<uint32_t>(steps);
    }
    EgmSensorMessage s;
    s.seqno = c.out_seqno;
    s.time_ms = static_cast<uint32_t>(now() * 1000);
    s.q_ref = c.q_ref;
    s.qd_ref = c.v_ref;
    const std::string bytes = encodeEgmSensor(s);
    if (sendto(c.fd, bytes.data(), bytes.size(), 0, reinterpret_cast<const sockaddr*>(&c.session.peer),
               sizeof c.session.peer) == static_cast<ssize_t>(bytes.size()))
      ++c.stats.replies;
    c.last_tx = Clock::now();
  }

  /// How far a datagram of run `s` with index `index`, arriving at `t`, is ahead of the robot's clock
  /// (periods; delays make it smaller, never larger).
  double offset(const Sequence& s, int64_t index, Clock::time_point t) const {
    return static_cast<double>(index) - seconds(t - s.t0) / config.period;
  }

  /// Why joints `q` cannot follow `from` after `dt` seconds, or "" if they can (dt < 0: `q` alone).
  std::string implausible(const Channel& c, const ArmVector& q, const ArmVector& from, double dt) const {
    for (int j = 0; j < kArmDof; ++j) {
      char text[160];
      if (q[j] < c.lower[j] - config.limit_tolerance || q[j] > c.upper[j] + config.limit_tolerance) {
        std::snprintf(text, sizeof text, "measured joint %d at %.4g rad, outside its limits [%.4g, %.4g]",
                      j + 1, q[j], c.lower[j], c.upper[j]);
        return text;
      }
      const double step = config.speed_margin * c.vmax[j] * dt + config.step_tolerance;
      if (dt >= 0 && std::abs(q[j] - from[j]) > step) {
        std::snprintf(text, sizeof text,
                      "measured joint %d moved %.4g rad in %.3g ms (at most %.4g at %.3g x its speed limit)",
                      j + 1, q[j] - from[j], dt * 1e3, step, config.speed_margin);
        return text;
      }
    }
    return "";
  }

  /// Whether the robot's time stamps of two datagrams `dseq` sequence numbers apart agree with its period
  /// (a candidate run's check, datagram to datagram).
  bool stampsAgree(uint32_t from, uint32_t to, int64_t dseq) const {
    if (from == 0 && to == 0) return true;  // a robot that does not stamp
    const double step = static_cast<int32_t>(to - from) * 1e-3;
    return std::abs(step - static_cast<double>(dseq) * config.period) <= config.stamp_tolerance;
  }

  /// How far (ms) a time stamp lies from the session's stamp clock. The session's stamps are checked
  /// against that clock, not against the previous datagram: one accepted datagram with a wrong but
  /// tolerable stamp must not make the genuine ones after it disagree.
  double stampError(const Sequence& s, uint32_t stamp, int64_t index) const {
    if (s.stamp_ref == 0 && stamp == 0) return 0;  // a robot that does not stamp
    return static_cast<int32_t>(stamp - s.stamp_ref) -
           static_cast<double>(index - s.index_ref) * config.period * 1e3 - s.stamp_bias;
  }

  /// Follows the robot's stamp clock slowly (0.05 ms per datagram: drift, not jitter) and moves its
  /// reference along so that the 32-bit differences never overflow.
  void followStamps(Sequence& s, double error) {
    s.stamp_bias += std::clamp(error, -0.05, 0.05);
    if (s.index - s.index_ref > (1 << 20)) {  // every 70 min
      const double ahead = static_cast<double>(s.index - s.index_ref) * config.period * 1e3 + s.stamp_bias;
      const int64_t whole = std::llround(ahead);
      s.stamp_ref += static_cast<uint32_t>(whole);
      s.index_ref = s.index;
      s.stamp_bias = ahead - static_cast<double>(whole);
    }
  }

  void takeStatus(Channel& c, const EgmRobotMessage& m) {
    if (m.motors == EgmRobotMessage::Motors::off || m.egm == EgmRobotMessage::Egm::error) {
      if (!latched) fault(FaultKind::communication, c, "the robot reports motors off or an EGM error");
    } else if (m.egm == EgmRobotMessage::Egm::stopped) {
      c.q_ref = c.q.cwiseMax(c.lower).cwiseMin(c.upper);  // EGM stopped: the robot ignores references
      c.v_ref.setZero();                                  // and restarts from where it stands
    }
  }

  /// A datagram of the session, in sequence, `d` periods after the last one, its stamp `stamp_error` ms
  /// off the session's stamp clock.
  void accept(Channel& c, const EgmRobotMessage& m, int64_t d, double stamp_error, Clock::time_point t) {
    Sequence& s = c.session;
    s.index += d;
    followStamps(s, stamp_error);
    // The lead estimate rises slowly (a robot clock faster than ours, by up to 5 % of a period per
    // datagram) and decays more slowly still (a slower robot clock, 1e-4 of a period per datagram: 100 ppm):
    // a run of early datagrams cannot drag it ahead.
    const double o = offset(s, s.index, t);
    s.lead += o > s.lead ? std::min(o - s.lead, 0.05) : -std::min(s.lead - o, 1e-4);
    s.last_seqno = m.seqno;
    s.last_tm = m.time_ms;
    // The robot samples its joints on its own fixed period: the step in sequence numbers, not the time
    // stamps (which may jitter), measures the time between two samples.
    const double dt = static_cast<double>(d) * config.period;
    c.qd = (1 - config.velocity_filter) * c.qd + config.velocity_filter * (m.q - c.q) / dt;
    c.q = m.q;
    c.last_rx = c.last_alive = t;
    c.tripped = false;
    c.rejections = 0;
    ++c.stats.received;
    takeStatus(c, m);
    reply(c, static_cast<int>(std::min<int64_t>(d, 5)));
  }

  /// The candidate becomes the session: the references restart from its measured joints, at rest.
  void adopt(Channel& c, Clock::time_point t) {
    if (c.stats.restarts > 0) c.stats.pending -= c.candidate.count;  // adopted after all
    c.session = c.candidate;
    c.session.stamp_ref = c.session.last_tm;
    c.session.index_ref = c.session.index;
    c.session.stamp_bias = 0;
    c.have_session = true;
    c.have_candidate = false;
    c.q = c.session.q;
    c.qd.setZero();
    c.q_ref = c.q.cwiseMax(c.lower).cwiseMin(c.upper);
    c.v_ref.setZero();
    c.out_seqno = 0;
    c.last_rx = c.last_alive = t;
    c.tripped = false;
    c.rejections = 0;
    ++c.stats.restarts;
    ++c.stats.received;
    takeStatus(c, c.session.last);
    reply(c, 0);
  }

  /// A datagram that is not the session's: it starts or continues the candidate run, which may be adopted.
  void consider(Channel& c, const sockaddr_in& from, const EgmRobotMessage& m, Clock::time_point t) {
    if (c.stats.restarts > 0) ++c.stats.pending;  // see EgmChannelStats::pending
    Sequence& s = c.candidate;
    const bool same = c.have_candidate && from.sin_port == s.peer.sin_port;
    const int64_t d = same ? static_cast<int32_t>(m.seqno - s.last_seqno) : 0;
    if (same && d <= 0 && d > -config.reorder_window) return;  // a late copy within the run
    // A run keeps the robot's pace: at most 1.5 periods early against its first datagram (a burst, such
    // as a flood, breaks it up before it reaches `confirm`).
    const bool continues = same && d >= 1 && d <= 2 && stampsAgree(s.last_tm, m.time_ms, d) &&
                           offset(s, s.index + d, t) <= 1.5 &&
                           implausible(c, m.q, s.q, static_cast<double>(d) * config.period).empty();
    if (continues) {
      s.index += d;
      s.lead = std::max(s.lead, offset(s, s.index, t));
      ++s.count;
    } else {
      if (!implausible(c, m.q, m.q, -1).empty()) {
        ++c.stats.implausible;
        c.have_candidate = false;
        return;
      }
      s = Sequence();
      s.peer = from;
      s.t0 = t;
      s.count = 1;
      c.have_candidate = true;
    }
    s.last_seqno = m.seqno;
    s.last_tm = m.time_ms;
    s.q = m.q;
    s.last = m;
    if (s.count < config.confirm) return;
    if (c.have_session && !c.tripped) {
      const double silent = seconds(t - c.last_alive);
      if (silent < config.takeover) return;  // the old session still speaks
      // A robot that restarted its session has not teleported: within the watchdog time its joints are
      // where the old session's last sample allows.
      if (seconds(t - c.last_rx) < config.watchdog &&
          !implausible(c, s.q, c.q, seconds(t - c.last_rx)).empty()) {
        ++c.stats.implausible;
        return;
      }
    }
    adopt(c, t);
  }

  void receive(Channel& c) {
    std::array<char, 2048> buffer;
    for (;;) {  // drain the socket: the newest datagrams matter
      sockaddr_in from{};
      Clock::time_point t;
      const ssize_t n = receiveOne(c.fd, buffer, from, t);
      if (n < 0) return;  // EAGAIN: drained
      std::lock_guard<std::mutex> lock(mutex);
      if (from.sin_addr.s_addr != robot_addr.s_addr || (c.pinned_port && from.sin_port != c.pinned_port)) {
        ++c.stats.foreign;
        continue;
      }
      EgmRobotMessage m;
      if (static_cast<size_t>(n) >= buffer.size() ||
          !decodeEgmRobot(buffer.data(), static_cast<size_t>(n), m)) {
        ++c.stats.malformed;
        continue;
      }
      if (c.have_session && from.sin_port == c.session.peer.sin_port) {
        Sequence& s = c.session;
        const int64_t d = static_cast<int32_t>(m.seqno - s.last_seqno);
        if (d <= 0 && d > -config.reorder_window) {  // reordered or duplicated: the session is alive
          ++c.stats.stale;
          c.last_alive = t;
          continue;
        }
        if (d > 0 && offset(s, s.index + d, t) <= s.lead + config.seqno_window) {
          // The speed bound's time is capped at the watchdog's: a sample after a longer run of rejections
          // comes when the channel has faulted (and the references no longer follow the feedback).
          const double dt = std::min(static_cast<double>(d) * config.period, config.watchdog);
          const double stamp_error = stampError(s, m.time_ms, s.index + d);
          std::string why = std::abs(stamp_error) <= config.stamp_tolerance * 1e3
                                ? implausible(c, m.q, c.q, dt)
                                : "time stamp " + std::to_string(m.time_ms) + " ms is " +
                                      std::to_string(std::lround(stamp_error)) +
                                      " ms off the robot's clock for its sequence number";
          if (why.empty()) {
            accept(c, m, d, stamp_error, t);
          } else {
            ++c.stats.implausible;
            if (++c.rejections >= config.max_rejections && !latched)
              fault(FaultKind::communication, c,
                    std::to_string(c.rejections) + " implausible samples in a row, the last: " + why);
          }
          continue;
        }
        if (d > 0) ++c.stats.ahead;  // ahead of the clock; far below is a restart: both are candidates
      }
      consider(c, from, m, t);
    }
  }

  void watch() {
    std::lock_guard<std::mutex> lock(mutex);
    const Clock::time_point t = Clock::now();
    for (Channel& c : channels) {
      if (!c.have_session) continue;
      if (!c.tripped && seconds(t - c.last_rx) > config.watchdog) {
        c.tripped = true;
        ++c.stats.watchdog_trips;
        fault(FaultKind::communication, c,
              "no accepted datagram for " + std::to_string(static_cast<int>(1000 * config.watchdog)) + " ms");
      }
      // A silent robot still gets the ramp to zero, on our own clock, at the session's endpoint.
      if (c.tripped && c.v_ref.cwiseAbs().maxCoeff() > 0 && seconds(t - c.last_tx) >= config.period) {
        reply(c, 1);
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
    const int pinned = side == ArmSide::left ? config.robot_port_left : config.robot_port_right;
    c.pinned_port = htons(static_cast<uint16_t>(pinned));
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
    const int on = 1;
    setsockopt(c.fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on);  // without it: the time of reading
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

std::map<std::string, std::map<std::string, long>> EgmRobot::linkCounters() const {
  std::map<std::string, std::map<std::string, long>> out;
  for (ArmSide side : {ArmSide::left, ArmSide::right}) {
    const EgmChannelStats s = stats(side);
    out[std::string("egm_") + toString(side)] = {
        {"received", s.received}, {"replies", s.replies},
        {"stale", s.stale},       {"malformed", s.malformed},
        {"foreign", s.foreign},   {"pending", s.pending},
        {"ahead", s.ahead},       {"implausible", s.implausible},
        {"sessions", s.restarts}, {"watchdog_trips", s.watchdog_trips}};
  }
  return out;
}

bool EgmRobot::connected() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  for (const auto& c : impl_->channels)
    if (!c.have_session || c.tripped) return false;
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
  impl_->command.setZero();  // the references go on from where they are: no jump
}

EgmChannelStats EgmRobot::stats(ArmSide side) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->channels[static_cast<int>(side)].stats;
}

}  // namespace clearview
