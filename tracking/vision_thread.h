#pragma once
/// \file vision_thread.h
/// The tracker in its own thread, at camera rate: the control loop hands it images and picks up results
/// without ever waiting on detection (live), or waits for a given frame's result (the simulator, which must
/// be deterministic). Also merges each frame's measurements into the observation the 250 Hz loop uses.

#include "core/observation.h"
#include "tracking/object_tracker.h"

#include <condition_variable>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

template <class Type>
class vpImage;

namespace clearview {

struct VisionResult {
  long frame = 0;             ///< submission count, from 0
  double capture_time = 0.0;  ///< s
  std::vector<ObjectEstimate> estimates;
  int tags = 0;  ///< tags detected in the image
  std::vector<TagDetection> tag_detections;
  double processing_ms = 0.0;  ///< detection, pose and model tracking
};

class VisionThread {
 public:
  /// `drop_when_busy`: a live camera's frames replace the one waiting while the tracker is busy (the
  /// newest image wins, drops are counted); otherwise every frame is processed in order.
  VisionThread(std::unique_ptr<ObjectTracker> tracker, bool drop_when_busy);
  ~VisionThread();  ///< finishes the frame in progress and joins
  VisionThread(const VisionThread&) = delete;
  VisionThread& operator=(const VisionThread&) = delete;

  void submit(double capture_time, const vpImage<unsigned char>& image);
  /// The newest finished result not returned before, if any.
  std::optional<VisionResult> poll();
  /// Blocks until the frame captured at `capture_time` is processed, and returns its result (and drops
  /// older unreturned ones). Throws std::logic_error if no such frame was submitted.
  VisionResult waitFor(double capture_time);
  /// What a thread of the vision pipeline threw (the tracker's own, or the camera's through this): the
  /// first failure is kept, the tracker stops, and poll() and waitFor() throw it from then on (as a
  /// std::runtime_error naming the thread), so that the control loop learns of it and can stop the robot.
  void fail(const std::string& thread, std::exception_ptr error);
  long dropped() const;
  const Scene& scene() const { return tracker_->scene(); }

 private:
  void run();

  std::unique_ptr<ObjectTracker> tracker_;
  const bool drop_when_busy_;
  mutable std::mutex mutex_;
  std::condition_variable wake_, done_;
  struct Pending;
  std::deque<std::unique_ptr<Pending>> queue_;
  std::deque<VisionResult> results_;
  std::vector<double> submitted_;  ///< capture times not yet returned
  long frames_ = 0, dropped_ = 0;
  bool stop_ = false;
  std::string failure_;        ///< "<thread>: <what>" of the first failure, empty while none
  void throwIfFailed() const;  ///< (with mutex_ held)
  std::thread worker_;
};

/// Whether the tracker should find each object where it is now predicted to be (see
/// tagsExpectedVisible): an object that has left the image, or shows its tags only cut or edge-on, cannot
/// be expected to be found, and its absence is no sign of trouble.
struct Expected {
  bool goal = true;
  std::array<bool, kMaxOccluders> occluders = filled(true);

  static std::array<bool, kMaxOccluders> filled(bool value) {
    std::array<bool, kMaxOccluders> a;
    a.fill(value);
    return a;
  }
};

/// An occluder held unseen stands still from `now` on once its points are older than its velocity's
/// horizon (ObservedOccluder::velocity_horizon_s): its velocity is zeroed until it is found again.
void stopStaleVelocities(Observation& current, double now);

/// Merges one frame's measurements (`fresh`, already moved to the present; `fresh.time` is its capture
/// time) into `current`, whose points the caller keeps propagating with the camera's motion:
/// - an object found in the frame replaces its points;
/// - one not found keeps its previous points while its last sighting is younger than `lost_timeout` (s);
/// - after that, if it is not `expected` to be found, its points are kept as they are (predicted from the
///   camera's motion); if it is, they become invalid and the object is reported lost (it should be seen
///   and is not: hidden, or the tracker failed), and the controller holds the camera.
void mergeObservation(const Observation& fresh, double lost_timeout, const Expected& expected,
                      Observation& current);

}  // namespace clearview
