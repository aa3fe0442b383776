#include "servo/servo_controller.h"

#include "servo/controller.h"
#include "servo/ibvs_controller.h"

namespace clearview {

std::unique_ptr<ServoController> createController(const DualArmModel& model, const CameraIntrinsics& camera,
                                                  const ControllerConfig& config) {
  if (config.mode == ControllerMode::ibvs) return std::make_unique<IbvsController>(model, camera, config);
  return std::make_unique<Controller>(model, camera, config);
}

}  // namespace clearview
