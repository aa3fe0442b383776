#pragma once
/// \file run_plots.h
/// PNG plots of a simulation run from its log.csv, drawn by gnuplot (gnuplot-nox, pngcairo): the script is
/// left in the run directory (plots.gp) so that a user can re-run or adapt it.

#include "app/scenario.h"

#include <string>

namespace clearview::app {

/// Writes plots.gp and renders image_trails.png (Fig. 4 style), velocities.png (Fig. 5 style: master vs
/// slave TCP velocity in the camera frame) and states.png (FSM state and occlusion margin over time).
/// Returns false (with a message on stderr) when gnuplot is missing or fails; the run is not affected.
bool renderPlots(const std::string& run_dir, const Scenario& scenario);

}  // namespace clearview::app
