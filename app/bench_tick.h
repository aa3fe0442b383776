#pragma once
/// \file bench_tick.h
/// `clearview bench tick`: the controller's tick (QP build and solve) with 1, 2, 4 and 8 occluders, on
/// ticks recorded from a cluttered run.

namespace clearview::app {

/// Prints the figures (a table, or JSON with `json`); returns the exit code.
int benchTick(bool json);

}  // namespace clearview::app
