#include "robots/robot.h"

#include <cstdio>

namespace clearview {

const char* toString(FaultKind kind) {
  switch (kind) {
    case FaultKind::position_limit:
      return "position_limit";
    case FaultKind::velocity_limit:
      return "velocity_limit";
    case FaultKind::acceleration_limit:
      return "acceleration_limit";
    case FaultKind::invalid_command:
      return "invalid_command";
    case FaultKind::communication:
      return "communication";
  }
  return "unknown";
}

std::string Fault::describe() const {
  char text[256];
  const bool has_limit = kind == FaultKind::position_limit || kind == FaultKind::velocity_limit ||
                         kind == FaultKind::acceleration_limit;
  if (joint >= 0 && has_limit)
    std::snprintf(text, sizeof text, "t=%.4f s %s: %s arm joint %d value %.6g limit %.6g", time,
                  toString(kind), toString(role), joint + 1, value, limit);
  else if (joint >= 0)
    std::snprintf(text, sizeof text, "t=%.4f s %s: %s arm joint %d value %.6g", time, toString(kind),
                  toString(role), joint + 1, value);
  else
    std::snprintf(text, sizeof text, "t=%.4f s %s", time, toString(kind));
  std::string out = text;
  if (!detail.empty()) out += ": " + detail;
  return out;
}

}  // namespace clearview
