// The hand-off from the control loop to the outputs' thread: the ring itself, log.csv written from the
// column table, nothing lost or dropped silently, and a failure on the outputs' thread reaching the loop.

#include "app/run_log.h"
#include "app/run_output.h"
#include "app/spsc_ring.h"

#include <visp3/core/vpImage.h>
#include <visp3/io/vpImageIo.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include <sys/stat.h>

namespace clearview::app {
namespace {

namespace fs = std::filesystem;

CameraIntrinsics camera() {
  CameraIntrinsics c;
  c.px = c.py = 600;
  c.u0 = 320;
  c.v0 = 240;
  c.width = 640;
  c.height = 480;
  return c;
}

std::vector<std::string> lines(const std::string& file) {
  std::ifstream in(file);
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);)
    out.push_back(line);
  return out;
}

std::vector<std::string> fields(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream in(line);
  for (std::string f; std::getline(in, f, ',');)
    out.push_back(f);
  return out;
}

fs::path freshDirectory(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "clearview-run-output" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

OutputTick tickAt(long k) {
  OutputTick t;
  t.k = k;
  t.t = k * 0.004;
  t.logged = true;
  t.q.setConstant(0.001 * k);
  return t;
}

TEST(SpscRing, HandsEveryElementOverInOrderBetweenTwoThreads) {
  SpscRing<long> ring(7);
  EXPECT_EQ(ring.capacity(), 7u);
  constexpr long kCount = 200000;
  std::thread producer([&] {
    for (long i = 0; i < kCount;) {
      if (long* slot = ring.back()) {
        *slot = i++;
        ring.push();
      } else {
        std::this_thread::yield();
      }
    }
  });
  long expected = 0, out_of_order = 0;
  while (expected < kCount) {
    if (const long* value = ring.front()) {
      if (*value != expected) ++out_of_order;
      ++expected;
      ring.pop();
    } else {
      std::this_thread::yield();
    }
  }
  producer.join();
  EXPECT_EQ(out_of_order, 0);
  EXPECT_EQ(ring.front(), nullptr);
}

TEST(SpscRing, IsFullAtItsCapacityAndEmptyAgainAfterPops) {
  SpscRing<int> ring(3);
  for (int i = 0; i < 3; ++i) {
    ASSERT_NE(ring.back(), nullptr);
    *ring.back() = i;
    ring.push();
  }
  EXPECT_EQ(ring.back(), nullptr);
  for (int i = 0; i < 3; ++i) {
    ASSERT_NE(ring.front(), nullptr);
    EXPECT_EQ(*ring.front(), i);
    ring.pop();
  }
  EXPECT_EQ(ring.front(), nullptr);
}

TEST(LogColumns, HaveUniqueNamesAndEveryRowHasOneFieldPerColumn) {
  std::set<std::string> names;
  for (const LogColumn& c : logColumns())
    EXPECT_TRUE(names.insert(c.name).second) << c.name;
  EXPECT_EQ(names.size(), logColumns().size());
  for (const char* name : {"t", "state", "q_cam1", "qd_tool7", "true_occlusion_margin", "holding",
                           "slide_speed", "slide_object"})
    EXPECT_EQ(names.count(name), 1u) << name;

  const fs::path dir = freshDirectory("columns");
  {
    RunLog log((dir / "log.csv").string(), 2, 1);
    log.write(tickAt(0));
    log.write(tickAt(1));
    log.close();
  }
  const auto text = lines((dir / "log.csv").string());
  ASSERT_EQ(text.size(), 3u);
  EXPECT_EQ(fields(text[0]).size(), logColumns().size());
  EXPECT_EQ(fields(text[1]).size(), logColumns().size());
  EXPECT_EQ(fields(text[2])[0], "0.0040");
  EXPECT_EQ(fields(text[2])[2], "0.001");  // q_cam1
}

TEST(RunOutput, AnUnpacedRunWaitsForRoomAndLosesNoTick) {
  const fs::path dir = freshDirectory("unpaced");
  RunOutputConfig config;
  config.log_file = (dir / "log.csv").string();
  config.ticks = 5000;
  config.capacity = 4;  // far fewer than the ticks: the loop has to wait
  RunOutput output(camera(), config);
  for (long k = 0; k < 5000; ++k)
    output.push(tickAt(k));
  output.finish();
  EXPECT_EQ(output.droppedTicks(), 0);
  const auto text = lines(config.log_file);
  ASSERT_EQ(text.size(), 5001u);
  for (long k = 0; k < 5000; ++k)  // every tick once, in order
    ASSERT_NEAR(std::stod(fields(text[k + 1])[0]), k * 0.004, 1e-4) << "row " << k + 1;
}

TEST(RunOutput, APacedRunCountsWhatItDropsAndWritesTheRest) {
  const fs::path dir = freshDirectory("paced");
  RunOutputConfig config;
  config.log_file = (dir / "log.csv").string();
  config.ticks = 20000;
  config.capacity = 1;
  config.paced = true;
  RunOutput output(camera(), config);
  for (long k = 0; k < 20000; ++k)
    output.push(tickAt(k));
  output.finish();
  const long rows = static_cast<long>(lines(config.log_file).size()) - 1;
  std::printf("capacity 1, 20000 ticks pushed without pause: %ld written, %ld dropped\n", rows,
              output.droppedTicks());
  EXPECT_EQ(rows + output.droppedTicks(), 20000);
  EXPECT_GT(rows, 0);
}

/// The column's index in log.csv's header.
size_t column(const std::string& header, const std::string& name) {
  const std::vector<std::string> names = fields(header);
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) throw std::runtime_error("log.csv has no column " + name);
  return static_cast<size_t>(it - names.begin());
}

// The referee (RunRecorder) observes every tick and fills its truth before the row is written: an unpaced
// run does that on the outputs' thread, off the loop.
TEST(RunOutput, AnUnpacedRunsObserverFillsEveryTickOnTheOutputsThreadBeforeItsRow) {
  const fs::path dir = freshDirectory("observer-unpaced");
  RunOutputConfig config;
  config.log_file = (dir / "log.csv").string();
  config.ticks = 3000;
  config.capacity = 4;
  long seen = 0, on_loop = 0;
  const std::thread::id loop = std::this_thread::get_id();
  config.observe = [&](OutputTick& tick) {
    ++seen;
    if (std::this_thread::get_id() == loop) ++on_loop;
    tick.true_margin = 0.5 * static_cast<double>(tick.k);
  };
  RunOutput output(camera(), config);
  for (long k = 0; k < 3000; ++k)
    output.push(tickAt(k));
  output.finish();
  EXPECT_EQ(seen, 3000);
  EXPECT_EQ(on_loop, 0) << "the observer ran on the loop's thread";
  const auto text = lines(config.log_file);
  ASSERT_EQ(text.size(), 3001u);
  const size_t margin = column(text[0], "true_occlusion_margin");
  for (long k = 0; k < 3000; ++k)
    ASSERT_NEAR(std::stod(fields(text[k + 1])[margin]), 0.5 * k, 1e-9) << "row " << k + 1;
}

// A paced run drops ticks from the outputs when they fall behind; the referee must still count each one
// (a collision in a dropped tick is a collision), so there it runs in push(), on the loop's thread. The
// outputs are held back without timing: log.csv is a FIFO that nobody reads until the loop is done, so
// the outputs' thread blocks once the pipe is full and every tick after that is dropped.
TEST(RunOutput, APacedRunsObserverSeesTheTicksItDropsAndFillsTheRowsItWrites) {
  const fs::path dir = freshDirectory("observer-paced");
  const fs::path fifo = dir / "log.csv";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0) << fifo;
  std::atomic<bool> pushed{false};
  std::string log;
  std::thread reader([&] {
    std::ifstream in(fifo);  // opens when the log's writer does
    while (!pushed.load())
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    log.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  });
  RunOutputConfig config;
  config.log_file = fifo.string();
  config.ticks = 20000;
  config.capacity = 1;
  config.paced = true;
  long seen = 0, off_loop = 0;
  const std::thread::id loop = std::this_thread::get_id();
  config.observe = [&](OutputTick& tick) {
    ++seen;
    if (std::this_thread::get_id() != loop) ++off_loop;
    tick.true_margin = 0.5 * static_cast<double>(tick.k);
  };
  {
    RunOutput output(camera(), config);
    for (long k = 0; k < 20000; ++k)
      output.push(tickAt(k));
    pushed = true;
    output.finish();
    EXPECT_GT(output.droppedTicks(), 10000) << "the blocked outputs dropped too few ticks";
    EXPECT_EQ(seen, 20000) << "every tick observed, dropped or not";
    EXPECT_EQ(off_loop, 0);
  }
  reader.join();
  std::vector<std::string> text;
  std::stringstream in(log);
  for (std::string line; std::getline(in, line);)
    text.push_back(line);
  ASSERT_GT(text.size(), 1u);
  const size_t margin = column(text[0], "true_occlusion_margin"), time = column(text[0], "t");
  for (size_t i = 1; i < text.size(); ++i) {
    const std::vector<std::string> f = fields(text[i]);
    ASSERT_NEAR(std::stod(f[margin]), 0.5 * std::round(std::stod(f[time]) / 0.004), 1e-9) << "row " << i;
  }
}

TEST(RunOutput, APacedRunThatDropsTicksKeepsEachImageWithItsTick) {
  const fs::path dir = freshDirectory("paced-images");
  RunOutputConfig config;
  config.log_file = (dir / "log.csv").string();
  config.ticks = 3000;
  config.capacity = 2;
  config.paced = true;
  config.record_camera = (dir / "cam%04d.png").string();
  vpImage<unsigned char> image(64, 64);
  {
    RunOutput output(camera(), config);
    for (long k = 0; k < 3000; ++k) {
      OutputTick tick = tickAt(k);
      image = static_cast<unsigned char>(k % 251);
      output.push(tick, &image);
      std::this_thread::sleep_for(std::chrono::microseconds(50));  // faster than the thread drains 2 slots
    }
    output.finish();
    std::printf("3000 ticks with an image each, 50 us apart: %ld dropped\n", output.droppedTicks());
  }
  // Every tick written has its own image in the recording, in order, and no image without its tick.
  const auto rows = lines(config.log_file);
  ASSERT_GT(rows.size(), 1u);
  long frames = 0, mismatched = 0;
  for (size_t r = 1; r < rows.size(); ++r) {
    const long k = std::lround(std::stod(fields(rows[r])[0]) / 0.004);
    char name[32];
    std::snprintf(name, sizeof name, "cam%04ld.png", frames);
    if (!fs::exists(dir / name)) break;
    vpImage<unsigned char> read;
    vpImageIo::read(read, (dir / name).string());
    if (read[10][10] != k % 251) ++mismatched;
    ++frames;
  }
  EXPECT_EQ(frames, static_cast<long>(rows.size()) - 1);
  EXPECT_EQ(mismatched, 0);
}

TEST(RunOutput, EachCameraImageIsRecordedWithItsOwnTick) {
  const fs::path dir = freshDirectory("images");
  RunOutputConfig config;
  config.ticks = 40;
  config.capacity = 4;  // the loop waits for room: the images' ring fills too
  config.record_camera = (dir / "cam%04d.png").string();
  RunOutput output(camera(), config);
  ASSERT_TRUE(output.wantsImages());
  vpImage<unsigned char> image(480, 640);
  for (long k = 0; k < 40; ++k) {
    OutputTick tick = tickAt(k);
    tick.logged = false;
    image = static_cast<unsigned char>(k);
    output.push(tick, k % 2 == 0 ? &image : nullptr);  // an image every other tick, grey level k
  }
  output.finish();
  for (int frame = 0; frame < 20; ++frame) {
    char name[32];
    std::snprintf(name, sizeof name, "cam%04d.png", frame);
    vpImage<unsigned char> read;
    vpImageIo::read(read, (dir / name).string());
    EXPECT_EQ(static_cast<int>(read[100][100]), 2 * frame) << name;
  }
  EXPECT_FALSE(fs::exists(dir / "cam0020.png"));
}

TEST(RunOutput, AFailureOnItsThreadReachesTheLoopNamingTheFile) {
  const fs::path dir = freshDirectory("failure");
  RunOutputConfig config;
  config.ticks = 100;
  const std::string bad = (dir / "missing-folder" / "view%04d.png").string();
  config.record = bad;  // its first frame cannot be written
  config.vision_rate_hz = 50;
  RunOutput output(camera(), config);
  std::string message;
  try {
    for (long k = 0; k < 100; ++k)
      output.push(tickAt(k));
    output.finish();
  } catch (const std::exception& e) {
    message = e.what();
  }
  EXPECT_NE(message.find("missing-folder"), std::string::npos) << message;
}

}  // namespace
}  // namespace clearview::app
