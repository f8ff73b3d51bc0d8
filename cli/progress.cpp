#include "progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace idvr::cli {

namespace {
constexpr auto kQuietPeriod = std::chrono::seconds(1);
constexpr auto kPollPeriod = std::chrono::milliseconds(200);

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}
}  // namespace

Progress::Progress(int width, int height, int frames)
    : enabled_(::isatty(STDERR_FILENO) == 1),
      width_(width),
      height_(height),
      frames_(frames),
      start_(std::chrono::steady_clock::now()) {
  if (enabled_) watcher_ = std::thread([this] { watch(); });
}

Progress::~Progress() {
  stop();
  // An error message must not be glued to the end of the progress line.
  if (shown_) std::fputs("\n", stderr);
}

void Progress::startFrame(int index) {
  std::lock_guard lock(mutex_);
  frame_ = index;
}

void Progress::finish() {
  stop();
  if (!shown_) return;
  const double seconds = secondsSince(start_);
  if (frames_ == 0)
    std::fprintf(stderr, " done in %.1f s\n", seconds);
  else
    std::fprintf(stderr, "\rrendered %d frames of %dx%d in %.1f s\033[K\n", frames_, width_,
                 height_, seconds);
  shown_ = false;
}

std::string Progress::statusLine() const {
  char line[128];
  if (frames_ == 0)
    std::snprintf(line, sizeof line, "rendering %dx%d ...", width_, height_);
  else
    std::snprintf(line, sizeof line, "\rrendering %dx%d: frame %d/%d", width_, height_, frame_ + 1,
                  frames_);
  return line;
}

void Progress::watch() {
  std::unique_lock lock(mutex_);
  while (!stopping_) {
    wake_.wait_for(lock, kPollPeriod);
    if (stopping_ || std::chrono::steady_clock::now() - start_ < kQuietPeriod) continue;
    const std::string line = statusLine();
    if (line == lastLine_) continue;
    std::fputs(line.c_str(), stderr);
    std::fflush(stderr);
    lastLine_ = line;
    shown_ = true;
  }
}

void Progress::stop() {
  if (!watcher_.joinable()) return;
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  watcher_.join();
}

}  // namespace idvr::cli
