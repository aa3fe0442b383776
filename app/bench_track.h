#pragma once
/// \file bench_track.h
/// `clearview bench track`: AprilTag detection and pose per 640x480 frame, ours beside ViSP's
/// vpDetectorAprilTag and libapriltag with their own defaults, on Debian's recorded sheet and on the
/// synthetic camera's frames (clean, noisy, blurred).

namespace clearview::app {

/// Prints the figures (a table, or JSON with `json`); returns the exit code.
int benchTrack(bool json);

}  // namespace clearview::app
