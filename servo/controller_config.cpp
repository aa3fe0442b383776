#include "servo/controller_config.h"

namespace clearview {

const char* toString(ControllerMode mode) {
  switch (mode) {
    case ControllerMode::qp_fsm:
      return "qp-fsm";
    case ControllerMode::qp_no_occlusion:
      return "qp-no-occlusion";
    case ControllerMode::ibvs:
      return "ibvs";
  }
  return "unknown";
}

const char* toString(OcclusionMode mode) {
  switch (mode) {
    case OcclusionMode::robust:
      return "robust";
    case OcclusionMode::nominal:
      return "nominal";
    case OcclusionMode::off:
      return "off";
  }
  return "unknown";
}

}  // namespace clearview
