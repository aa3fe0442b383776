#include "app/interrupt.h"

#include <csignal>

namespace clearview::app {
namespace {

std::atomic<bool> g_stop{false};

void onInterrupt(int) {
  g_stop.store(true);
}

}  // namespace

const std::atomic<bool>& stopOnInterrupt() {
  std::signal(SIGINT, onInterrupt);
  std::signal(SIGTERM, onInterrupt);
  std::signal(SIGHUP, onInterrupt);  // a dropped SSH session: ramp to rest and write, as for Ctrl-C
  return g_stop;
}

}  // namespace clearview::app
