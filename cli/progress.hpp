// Progress on stderr for renders that take a while. Silent unless stderr is a terminal, and
// silent for the first second, so quick renders and scripts see no noise.
#pragma once

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

namespace idvr::cli {

class Progress {
 public:
  // frames == 0: a single frame ("rendering WxH ... done in X s"); otherwise a frame counter.
  Progress(int width, int height, int frames);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void startFrame(int index);
  // Ends the progress line with the total time (only if anything was shown).
  void finish();

 private:
  void watch();
  void stop();
  std::string statusLine() const;  // caller holds mutex_

  bool enabled_ = false;
  int width_, height_, frames_;
  int frame_ = 0;
  bool shown_ = false;
  bool stopping_ = false;
  std::string lastLine_;
  std::chrono::steady_clock::time_point start_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::thread watcher_;
};

}  // namespace idvr::cli
