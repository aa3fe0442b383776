#include "tracking/vision_thread.h"

#include <visp3/core/vpImage.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>

namespace clearview {

struct VisionThread::Pending {
  long frame;
  double time;
  vpImage<unsigned char> image;
};

VisionThread::VisionThread(std::unique_ptr<ObjectTracker> tracker, bool drop_when_busy)
    : tracker_(std::move(tracker)), drop_when_busy_(drop_when_busy), worker_([this] { run(); }) {}

VisionThread::~VisionThread() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  worker_.join();
}

void VisionThread::submit(double capture_time, const vpImage<unsigned char>& image) {
  auto p = std::make_unique<Pending>();
  p->time = capture_time;
  p->image = image;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    p->frame = frames_++;
    if (drop_when_busy_ && !queue_.empty()) {
      dropped_ += static_cast<long>(queue_.size());
      for (const auto& q : queue_)
        submitted_.erase(std::remove(submitted_.begin(), submitted_.end(), q->time), submitted_.end());
      queue_.clear();
    }
    submitted_.push_back(capture_time);
    queue_.push_back(std::move(p));
  }
  wake_.notify_one();
}

void VisionThread::run() {
  for (;;) {
    std::unique_ptr<Pending> p;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [this] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping, nothing left
      p = std::move(queue_.front());
      queue_.pop_front();
    }
    VisionResult r;
    r.frame = p->frame;
    r.capture_time = p->time;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      r.estimates = tracker_->track(p->image);
    } catch (...) {
      fail("the tracker's thread", std::current_exception());
      return;
    }
    r.processing_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    r.tag_detections = tracker_->lastTags();
    r.tags = static_cast<int>(r.tag_detections.size());
    {
      std::lock_guard<std::mutex> lock(mutex_);
      results_.push_back(std::move(r));
    }
    done_.notify_all();
  }
}

void VisionThread::fail(const std::string& thread, std::exception_ptr error) {
  std::string what = "unknown exception";
  try {
    std::rethrow_exception(error);
  } catch (const std::exception& e) {
    what = e.what();
  } catch (...) {
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (failure_.empty()) failure_ = thread + ": " + what;
    stop_ = true;
  }
  wake_.notify_all();
  done_.notify_all();
}

void VisionThread::throwIfFailed() const {
  if (!failure_.empty()) throw std::runtime_error("vision failed in " + failure_);
}

std::optional<VisionResult> VisionThread::poll() {
  std::lock_guard<std::mutex> lock(mutex_);
  throwIfFailed();
  if (results_.empty()) return std::nullopt;
  VisionResult r = std::move(results_.back());
  results_.clear();
  submitted_.erase(
      std::remove_if(submitted_.begin(), submitted_.end(), [&](double t) { return t <= r.capture_time; }),
      submitted_.end());
  return r;
}

VisionResult VisionThread::waitFor(double capture_time) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (std::find(submitted_.begin(), submitted_.end(), capture_time) == submitted_.end())
    throw std::logic_error("VisionThread::waitFor: no frame captured at " + std::to_string(capture_time));
  auto ready = [&] {
    return std::any_of(results_.begin(), results_.end(),
                       [&](const VisionResult& r) { return r.capture_time == capture_time; });
  };
  done_.wait(lock, [&] { return ready() || !failure_.empty(); });
  throwIfFailed();
  while (results_.front().capture_time != capture_time)
    results_.pop_front();
  VisionResult r = std::move(results_.front());
  results_.pop_front();
  submitted_.erase(
      std::remove_if(submitted_.begin(), submitted_.end(), [&](double t) { return t <= capture_time; }),
      submitted_.end());
  return r;
}

long VisionThread::dropped() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return dropped_;
}

namespace {

template <size_t N>
bool anyValid(const std::array<ObservedPoint, N>& points, int count) {
  for (int i = 0; i < count; ++i)
    if (points[i].valid) return true;
  return false;
}

/// One object's part of the merge; see mergeObservation.
template <size_t N>
void mergeObject(const std::array<ObservedPoint, N>& fresh, int fresh_count, double t, double lost_timeout,
                 bool expected, std::array<ObservedPoint, N>& points, int& count, double& last_seen,
                 bool& lost) {
  if (anyValid(fresh, fresh_count)) {
    points = fresh;
    count = fresh_count;
    last_seen = t;
    lost = false;
  } else if (t - last_seen > lost_timeout && expected) {
    for (ObservedPoint& p : points)
      p.valid = false;
    lost = true;
  }
}

}  // namespace

void stopStaleVelocities(Observation& current, double now) {
  for (int k = 0; k < current.occluder_count; ++k) {
    ObservedOccluder& o = current.occluders[static_cast<size_t>(k)];
    if (now - o.time > o.velocity_horizon_s) o.velocity.setZero();
  }
}

void mergeObservation(const Observation& fresh, double lost_timeout, const Expected& expected,
                      Observation& current) {
  const double t = fresh.time;
  current.time = t;
  const bool goal_found = anyValid(fresh.goal, fresh.goal_count);
  mergeObject(fresh.goal, fresh.goal_count, t, lost_timeout, expected.goal, current.goal, current.goal_count,
              current.goal_time, current.goal_lost);
  if (goal_found)
    current.goal_solid = fresh.goal_solid;
  else if (current.goal_lost)
    current.goal_solid.count = 0;
  current.occluder_count = std::max(current.occluder_count, fresh.occluder_count);
  for (int k = 0; k < fresh.occluder_count; ++k) {
    const ObservedOccluder& in = fresh.occluders[k];
    ObservedOccluder& o = current.occluders[k];
    const bool found = anyValid(in.vertices, in.count);
    mergeObject(in.vertices, in.count, t, lost_timeout, expected.occluders[k], o.vertices, o.count, o.time,
                o.lost);
    if (found) {
      o.velocity = in.velocity;
      o.velocity_horizon_s = in.velocity_horizon_s;
      o.solid = in.solid;
    } else if (o.lost) {
      o.solid.count = 0;  // no pose: the safety layer keeps its own memory of the object
    }
  }
  current.tool = fresh.tool;  // for the record only: no hold
}

}  // namespace clearview
