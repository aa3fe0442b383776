#pragma once
/// \file interrupt.h
/// The one Ctrl-C flag of the `clearview` commands: SIGINT, SIGTERM and SIGHUP set it, the command's loop
/// polls it, finishes what it is doing and writes its outputs (logs flushed, recordings closed, reports
/// written).

#include <atomic>

namespace clearview::app {

/// Installs the SIGINT/SIGTERM/SIGHUP handler (again, if a signal reset it) and returns the flag it sets.
const std::atomic<bool>& stopOnInterrupt();

}  // namespace clearview::app
