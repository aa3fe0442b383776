#include "app/velocity_plot.h"

#include <visp3/gui/vpPlot.h>

namespace clearview::app {

VelocityPlot::VelocityPlot()
    : plot_(std::make_unique<vpPlot>(3, 540, 480, 700, 40, "clearview: master vs slave (camera frame)")) {
  const char* axes[] = {"x", "y", "z"};
  for (unsigned g = 0; g < 3; ++g) {
    plot_->initGraph(g, 2);
    plot_->setTitle(g, (std::string("v") + axes[g] + " (m/s)").c_str());
    plot_->setLegend(g, 0, "master");
    plot_->setLegend(g, 1, "TCP");
    plot_->setColor(g, 0, vpColor::blue);
    plot_->setColor(g, 1, vpColor::red);
    plot_->initRange(g, 0, 10, -0.06, 0.06);
  }
}

VelocityPlot::~VelocityPlot() = default;

void VelocityPlot::add(double t, const Eigen::Vector3d& master, const Eigen::Vector3d& slave) {
  for (unsigned g = 0; g < 3; ++g) {
    plot_->plot(g, 0, t, master[static_cast<int>(g)]);
    plot_->plot(g, 1, t, slave[static_cast<int>(g)]);
  }
}

}  // namespace clearview::app
