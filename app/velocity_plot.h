#pragma once
/// \file velocity_plot.h
/// Live plot (ViSP's vpPlot, its own X11 window) of the master's velocity reference against the slave TCP's
/// velocity, both in the camera frame, one graph per axis, over a sliding time window.

#include <Eigen/Core>

#include <memory>

class vpPlot;

namespace clearview::app {

class VelocityPlot {
 public:
  VelocityPlot();  ///< opens the window; needs a display
  ~VelocityPlot();
  void add(double t, const Eigen::Vector3d& master, const Eigen::Vector3d& slave);

 private:
  std::unique_ptr<vpPlot> plot_;
};

}  // namespace clearview::app
