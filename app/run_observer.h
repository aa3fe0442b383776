#pragma once
/// \file run_observer.h
/// What watches a run tick by tick and reports in summary.json: the run's referee (RunRecorder, its
/// TruthFigures), the controller's statistics (ControllerStats, its ControlFigures) and any other figure,
/// in a section of its own. An observer is one class;
/// RunLoop's constructor registers it with one line (docs/architecture.md, "Worked example: a new
/// observer").

#include <nlohmann/json_fwd.hpp>

#include <string>

namespace clearview::app {

struct OutputTick;

class RunObserver {
 public:
  virtual ~RunObserver() = default;
  /// Every tick, in order, before it is logged or drawn, after the observers registered before it (the
  /// referee first: it fills in the tick's truth). On the outputs' thread, or on the
  /// loop's inside RunOutput::push() when the run keeps pace (RunOutputConfig::observe): a paced run's
  /// ticks dropped from the outputs are observed too.
  virtual void tick(OutputTick& row) = 0;
  /// summary.json's key for this observer's section; empty: none (the referee's and the statistics'
  /// figures are RunSummary's parts, handed over by their own figures()).
  virtual std::string section() const { return {}; }
  /// After the outputs have stopped: the section's content (an object).
  virtual void summarize(nlohmann::json& section) const { (void)section; }
};

}  // namespace clearview::app
