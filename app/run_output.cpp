#include "app/run_output.h"

#include "app/camera_view.h"
#include "app/recording.h"
#include "app/run_log.h"
#include "app/scene_picture.h"
#include "app/velocity_plot.h"

#include <visp3/core/vpImage.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>

namespace clearview::app {
namespace {

constexpr auto kIdle = std::chrono::microseconds(500);  ///< the thread's sleep when the ring is empty
constexpr auto kFull = std::chrono::microseconds(100);  ///< the loop's wait for room in an unpaced run
constexpr std::size_t kImageSlots = 8;

/// Copies without reallocating once `to` has the size (vpImage's assignment copies and swaps).
void copyInto(vpImage<unsigned char>& to, const vpImage<unsigned char>& from) {
  if (to.getHeight() != from.getHeight() || to.getWidth() != from.getWidth())
    to.resize(from.getHeight(), from.getWidth());
  std::memcpy(to.bitmap, from.bitmap, from.getSize());
}

}  // namespace

struct RunOutput::TickImage {
  long k = -1;
  vpImage<unsigned char> image;
};

struct RunOutput::State {
  State(const CameraIntrinsics& camera, const RunOutputConfig& c)
      : log(c.log_file, c.ticks, c.log_decimation),
        view(camera, c.fov_margin_px, c.live),
        recording(c.record, c.vision_rate_hz),
        camera_recording(c.record_camera, c.vision_rate_hz),
        period(1.0 / c.vision_rate_hz) {
    if (view.isLive() && c.live_plot) plot = std::make_unique<VelocityPlot>();
    if (!c.mcap.file.empty()) mcap = std::make_unique<RunMcap>(c.mcap, camera);
    if (!c.scene_picture.empty() && c.mcap.scenario)
      picture = std::make_unique<ScenePicture>(*c.mcap.scenario, c.mcap.world_truth, camera);
    view.setWarning(c.warning);
  }

  RunLog log;
  CameraView view;
  Recording recording, camera_recording;
  std::unique_ptr<VelocityPlot> plot;
  std::unique_ptr<RunMcap> mcap;
  std::unique_ptr<ScenePicture> picture;
  vpImage<unsigned char> latest;  ///< the last camera image handed over
  bool have_latest = false;
  double period, next_render = 0.0;
};

RunOutput::RunOutput(const CameraIntrinsics& camera, const RunOutputConfig& config)
    : config_(config),
      state_(std::make_unique<State>(camera, config)),
      ticks_(config.capacity),
      images_(kImageSlots),
      events_(256) {
  if (config.live && !state_->view.isLive())
    std::fprintf(stderr, "clearview sim: no display ($DISPLAY unset): running headless\n");
  if (state_->view.isLive()) {
    std::fprintf(stderr, "clearview sim: live camera view open (q in the window stops)\n");
    config_.paced = true;
  }
  thread_ = std::thread([this] { run(); });
}

RunOutput::~RunOutput() {
  if (!closed_) abandon();
}

bool RunOutput::live() const {
  return state_->view.isLive();
}

bool RunOutput::wantsImages() const {
  return state_->camera_recording.active() || state_->recording.active() || state_->view.isLive() ||
         config_.save_view || state_->mcap;
}

void RunOutput::push(const OutputTick& tick, const vpImage<unsigned char>* image) {
  for (;;) {
    rethrowFailure();
    OutputTick* slot = ticks_.back();
    TickImage* image_slot = image ? images_.back() : nullptr;
    if (slot && (image_slot || !image || config_.paced)) {
      // The image first: the thread takes it with its tick. A paced run whose image slots are all taken
      // sends the tick without its image rather than wait.
      if (image_slot) {
        image_slot->k = tick.k;
        copyInto(image_slot->image, *image);
        images_.push();
      }
      *slot = tick;
      slot->has_image = image_slot != nullptr;
      if (config_.paced && config_.observe) config_.observe(*slot);  // the slot is the loop's until push
      ticks_.push();
      return;
    }
    if (config_.paced) {  // no room for the tick: neither it nor its image reaches the outputs
      ++dropped_ticks_;
      if (config_.observe) {  // but the observer sees it
        dropped_ = tick;
        config_.observe(dropped_);
      }
      return;
    }
    std::this_thread::sleep_for(kFull);
  }
}

bool RunOutput::takeEvent(ViewEvent& event) {
  const ViewEvent* e = events_.front();
  if (!e) return false;
  event = *e;
  events_.pop();
  return true;
}

void RunOutput::run() {
  try {
    for (;;) {
      if (OutputTick* tick = ticks_.front()) {
        process(*tick);
        ticks_.pop();
        continue;
      }
      // The loop publishes its last tick before it sets closing_: seen closing, an empty ring stays empty.
      if (closing_.load(std::memory_order_acquire) && !ticks_.front()) return;
      std::this_thread::sleep_for(kIdle);
    }
  } catch (...) {
    failure_ = std::current_exception();
    failed_.store(true, std::memory_order_release);
  }
}

void RunOutput::process(OutputTick& k) {
  State& s = *state_;
  if (!config_.paced && config_.observe) config_.observe(k);
  if (k.has_image) {
    const TickImage* image = images_.front();
    if (!image || image->k != k.k)  // push() hands each image over just before its tick
      throw std::logic_error("RunOutput: the camera image of tick " + std::to_string(k.k) + " is missing");
    s.camera_recording.add(image->image);
    copyInto(s.latest, image->image);
    s.have_latest = true;
    images_.pop();
  }
  // The log first: a view or a recording that fails on this tick ends the run, with its row kept.
  if (k.logged) s.log.write(k);
  if (s.mcap) s.mcap->tick(k, k.has_image ? &s.latest : nullptr);
  if (s.picture) s.picture->add(k);
  s.view.track(k.out.features, k.tool_uv);
  if (((s.view.isLive() || s.recording.active()) && k.t + 1e-12 >= s.next_render) || k.last) {
    if (s.have_latest) s.view.setBackground(s.latest);
    s.view.render(k.t, k.tool_uv, k.out);
    s.next_render += s.period;
    s.recording.add(s.view.image());
    if (s.view.isLive()) {
      auto send = [this](const ViewEvent& e) {
        if (ViewEvent* slot = events_.back()) {  // a full queue (the loop not reading) loses the event
          *slot = e;
          events_.push();
        }
      };
      ViewEvent e;
      if (!s.view.show()) {
        e.kind = ViewEvent::Kind::quit;
        send(e);
      }
      for (const std::string& key : s.view.takeKeys()) {
        e = ViewEvent();
        std::snprintf(e.key, sizeof e.key, "%s", key.c_str());
        send(e);
      }
      for (const Eigen::Vector2d& click : s.view.takeClicks()) {
        e = ViewEvent();
        e.kind = ViewEvent::Kind::click;
        e.click = click;
        send(e);
      }
      if (s.plot) s.plot->add(k.t, k.master_velocity_c, k.tcp_velocity_c);
    }
  }
}

void RunOutput::stop() {
  if (stopped_) return;
  stopped_ = true;
  closing_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
}

void RunOutput::rethrowFailure() {
  if (!failed_.load(std::memory_order_acquire)) return;
  stop();
  std::exception_ptr failure = failure_;
  failure_ = nullptr;
  failed_.store(false);
  if (failure) std::rethrow_exception(failure);
}

void RunOutput::finish() {
  stop();
  rethrowFailure();
  State& s = *state_;
  s.log.close();
  s.recording.close();
  s.camera_recording.close();
  if (s.mcap) s.mcap->close();
  if (s.picture) s.picture->write(config_.scene_picture);
  closed_ = true;
}

void RunOutput::abandon() {
  stop();
  closed_ = true;
  state_->log.flush();
  state_->recording.abandon();
  state_->camera_recording.abandon();
  try {  // what was handed over stays readable: the MCAP's summary and index are written
    if (state_->mcap) state_->mcap->close();
    if (state_->picture) state_->picture->write(config_.scene_picture);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "clearview: %s\n", e.what());
  }
}

CameraView& RunOutput::view() {
  return state_->view;
}

}  // namespace clearview::app
