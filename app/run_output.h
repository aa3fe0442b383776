#pragma once
/// \file run_output.h
/// Everything a run writes and draws, on its own thread: log.csv, the camera view (trails, overlays, the
/// live window and its keys and clicks, the live velocity plot), the video of the view and the raw camera
/// recording. The control loop hands each tick over through a lock-free ring (SpscRing) and reads the
/// window's events back the same way: the 250 Hz thread itself draws nothing, encodes nothing and writes
/// no file.
///
/// When the ring is full the loop waits for room, unless it keeps real-time pace (a real robot, a live
/// window, --realtime): then the tick is dropped from the outputs and counted (summary.json's
/// output_dropped_ticks), so that a stalled display or disk never holds the robot's commands back.

#include "app/output_tick.h"
#include "app/run_mcap.h"
#include "app/spsc_ring.h"
#include "core/camera_intrinsics.h"

#include <Eigen/Core>

#include <atomic>
#include <exception>
#include <functional>
#include <memory>
#include <string>
#include <thread>

template <class Type>
class vpImage;

namespace clearview::app {

class CameraView;

struct RunOutputConfig {
  std::string log_file;      ///< log.csv; empty: no log
  long ticks = 0;            ///< the run's length (for the log's size warning)
  int log_decimation = 1;    ///< a row every this many ticks
  double fov_margin_px = 0;  ///< drawn in the view
  double vision_rate_hz = 30;
  bool live = false;          ///< open the live window (when $DISPLAY is set)
  bool live_plot = false;     ///< and the velocity plot with it
  std::string record;         ///< the view's video or image sequence (Recording), empty: none
  std::string record_camera;  ///< the raw camera images likewise
  bool save_view = false;  ///< the last view is saved (camera_view.png): it needs the camera image under it
  bool paced = false;      ///< the loop keeps real-time pace: drop ticks rather than wait for room
  std::size_t capacity = 1024;  ///< ticks the ring holds (4 s at 250 Hz)
  /// Sees every tick before it is logged or drawn and may fill fields of it (the run's referee): on the
  /// outputs' thread when the loop waits for room, so that its work is off the loop; on the loop's thread,
  /// inside push(), when the run keeps pace and may drop ticks from the outputs. Empty: none.
  std::function<void(OutputTick&)> observe;
  RunMcapConfig mcap;         ///< the run as an MCAP file (mcap.file empty: none)
  std::string scene_picture;  ///< scene.png (ScenePicture, of mcap.scenario), empty: none
  /// A standing warning in the view's every frame (a safety layer off: unsafeReason()), empty: none.
  std::string warning;
};

/// What the live window reports back to the loop.
struct ViewEvent {
  enum class Kind { key, click, quit } kind = Kind::key;
  char key[16] = {};                                ///< a key's name as vpDisplay gives it (Kind::key)
  Eigen::Vector2d click = Eigen::Vector2d::Zero();  ///< px (Kind::click)
};

class RunOutput {
 public:
  /// Opens the log (throws std::runtime_error naming the file), the window and the velocity plot, and
  /// starts the thread.
  RunOutput(const CameraIntrinsics& camera, const RunOutputConfig& config);
  /// Abandons the outputs if neither finish() nor abandon() was called.
  ~RunOutput();
  RunOutput(const RunOutput&) = delete;
  RunOutput& operator=(const RunOutput&) = delete;

  /// The live window is open.
  bool live() const;
  /// The run keeps real-time pace: RunOutputConfig::paced, or the live window is open.
  bool paced() const { return config_.paced; }
  /// Camera images are of use: drawn under the view, or recorded raw.
  bool wantsImages() const;
  /// Hands over one tick with the camera image captured at it, if any (copied into a preallocated slot;
  /// the tick's has_image says whether it went along). A paced run's observer sees the copy here.
  /// Rethrows the output thread's failure (e.g. a video that cannot be written, an observer's throw).
  void push(const OutputTick& tick, const vpImage<unsigned char>* image = nullptr);
  /// The window's next event since the last call; false when there is none.
  bool takeEvent(ViewEvent& event);

  /// Drains the ring, stops the thread, then closes and checks the log and the recordings (throws
  /// std::runtime_error naming the file at fault, or the thread's own failure).
  void finish();
  /// Stops the thread after what was handed over is written, keeps the log and closes the recordings
  /// without checks: the way out of a failed run. Never throws.
  void abandon();

  /// Ticks dropped from the outputs (paced runs only).
  long droppedTicks() const { return dropped_ticks_; }
  /// The view as last drawn; only after finish() or abandon() (the thread owns it before).
  CameraView& view();

 private:
  struct State;  ///< what the thread owns: the log, the view, the recordings
  void run();
  void process(OutputTick& tick);
  void stop();
  /// Throws the thread's failure, if it had one.
  void rethrowFailure();

  RunOutputConfig config_;
  std::unique_ptr<State> state_;
  SpscRing<OutputTick> ticks_;
  struct TickImage;  ///< a camera image and the tick it belongs to
  SpscRing<TickImage> images_;
  SpscRing<ViewEvent> events_;
  std::atomic<bool> closing_{false}, failed_{false};
  std::exception_ptr failure_;
  long dropped_ticks_ = 0;
  OutputTick dropped_;  ///< a paced run's tick the ring had no room for, observed
  bool stopped_ = false;
  bool closed_ = false;  ///< finish() succeeded or abandon() ran
  std::thread thread_;
};

}  // namespace clearview::app
