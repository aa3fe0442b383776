#include "teleop/spacemouse_master.h"

#include <fcntl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <stdexcept>

namespace clearview {

SpaceMouseMaster::SpaceMouseMaster(const Config& config) : config_(config) {
  if (!(config.full_scale > 0) || !(config.max_displacement > 0))
    throw std::invalid_argument("spacemouse: full scale and displacement must be positive");
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (config.socket.size() >= sizeof addr.sun_path)
    throw std::runtime_error("spacemouse: socket path '" + config.socket + "' is too long");
  std::strncpy(addr.sun_path, config.socket.c_str(), sizeof addr.sun_path - 1);
  fd_ = socket(AF_UNIX, SOCK_STREAM, 0);
  if (fd_ < 0 || connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    const std::string why = std::strerror(errno);
    if (fd_ >= 0) close(fd_);
    fd_ = -1;
    throw std::runtime_error("spacemouse: cannot connect to spacenavd at " + config.socket + " (" + why +
                             "): is spacenavd running?");
  }
  fcntl(fd_, F_SETFL, fcntl(fd_, F_GETFL) | O_NONBLOCK);
}

SpaceMouseMaster::~SpaceMouseMaster() {
  if (fd_ >= 0) close(fd_);
}

MasterReading SpaceMouseMaster::read(double, const SlaveView&) {
  while (fd_ >= 0) {
    const ssize_t n = ::read(fd_, pending_ + pending_size_, sizeof pending_ - pending_size_);
    if (n == 0) {  // the daemon went away: stop, dead-man released
      close(fd_);
      fd_ = -1;
      reading_ = MasterReading();
      break;
    }
    if (n < 0) break;  // EAGAIN: drained
    pending_size_ += static_cast<size_t>(n);
    if (pending_size_ < sizeof pending_) continue;
    int32_t ev[8];
    std::memcpy(ev, pending_, sizeof ev);
    pending_size_ = 0;
    const double k = config_.max_displacement / config_.full_scale;
    if (ev[0] == 0) {  // motion: spacenavd's x right, y up, z towards the user
      reading_.position.x() = std::clamp(k * ev[1], -config_.max_displacement, config_.max_displacement);
      reading_.position.y() = std::clamp(-k * ev[2], -config_.max_displacement, config_.max_displacement);
      reading_.position.z() = std::clamp(-k * ev[3], -config_.max_displacement, config_.max_displacement);
    } else if ((ev[0] == 1 || ev[0] == 2) && ev[1] == config_.deadman_button) {
      reading_.enabled = ev[0] == 1;
    }
  }
  return reading_;
}

}  // namespace clearview
