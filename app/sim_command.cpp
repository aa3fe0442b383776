#include "app/commands.h"

#include <iostream>

namespace clearview::app {

int runSimCommand(const std::vector<std::string>& /*args*/) {
  std::cerr
      << "clearview sim: the simulator is not built yet.\n"
         "When it is, it will run the shared-autonomy controller of Nicolis et al. (RA-L 2018) on the\n"
         "simulated ABB YuMi: the camera arm keeps the teleoperated tool and the goal in view and out of\n"
         "the occluder's shadow (QP over joint accelerations, FSM S_S/S_A/S_C/S_O), driven by a scripted\n"
         "operator through the reach-behind-occluder scenario, writing log.csv, summary.json and plots\n"
         "into a run directory.\n"
         "Available now: `clearview model` (robot model summary and forward kinematics).\n";
  return kExitFailure;
}

}  // namespace clearview::app
