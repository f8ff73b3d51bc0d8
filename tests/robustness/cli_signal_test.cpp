// Signals: SIGINT and SIGTERM stop a long render with exit code 130 / 143 and leave no partial
// or temporary file (docs/cli.md). tests/cli/cli_tests.sh covers SIGTERM; this covers both, on
// the command-line programs of the same build tree.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>

#include "idvr/phantom.hpp"
#include "idvr/volume_io.hpp"
#include "support/test_support.hpp"

namespace fs = std::filesystem;

namespace {

// IDVR_TEST_OUTPUT_DIR is <build>/tests/output; the programs are in <build>/cli.
fs::path program(const char* name) {
  return fs::path(IDVR_TEST_OUTPUT_DIR).parent_path().parent_path() / "cli" / name;
}

void writeScene(const fs::path& dir) {
  auto volumes = idvr::makeNamedPhantom("spheres", 24);
  for (auto& [name, volume] : volumes) idvr::writeVolume(dir / (name + ".nii.gz"), volume);
  std::ofstream(dir / "scene.json") << R"({"version": 1,
    "volumes": {"field": {"path": "field.nii.gz"},
                "labels": {"path": "labels.nii.gz", "role": "labels"}},
    "objects": [{"name": "tumour", "importance": 10,
                 "region": {"labels": {"volume": "labels", "values": [3]}}, "field": "field",
                 "transfer_function": {"points": [[0, 1, 0.2, 0.1, 0], [1, 1, 0.3, 0.1, 0.9]]}}],
    "rest": {"field": "field",
             "transfer_function": {"points": [[0, 1, 1, 1, 0], [1, 1, 1, 1, 0.1]]}},
    "render": {"width": 48, "height": 48},
    "compositing": {"mode": "mimp-conical"}})";
}

// Starts a turntable of many frames, sends `signal` after the first frames are written, and
// returns the exit status.
int interruptTurntable(const fs::path& binary, const fs::path& dir, int signal) {
  const fs::path out = dir / "frames";
  fs::create_directories(out);
  const std::string scene = (dir / "scene.json").string();
  const std::string output = (out / "f.png").string();
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int devnull = ::open("/dev/null", O_WRONLY);
    ::dup2(devnull, 1);
    ::dup2(devnull, 2);
    ::execl(binary.c_str(), binary.c_str(), "render", scene.c_str(), "-o", output.c_str(),
            "--frames", "100000", "--threads", "1", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Wait for a first frame (at most 60 s: sanitizer builds are slow), then a little more.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  auto anyFrame = [&] {
    for (const auto& e : fs::directory_iterator(out)) {
      if (e.path().extension() == ".png" && e.path().filename().string()[0] != '.') return true;
    }
    return false;
  };
  while (!anyFrame() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  ::kill(pid, signal);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return status;
}

void expectCleanInterruption(int signal, int expectedCode) {
  const fs::path binary = program("idvr-reference");
  if (!fs::exists(binary)) GTEST_SKIP() << binary << " is not built";
  const fs::path dir = testOutputDir("robustness/signal-" + std::to_string(signal));
  fs::remove_all(dir / "frames");
  writeScene(dir);
  const int status = interruptTurntable(binary, dir, signal);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal "
                                 << (WIFSIGNALED(status) ? WTERMSIG(status) : 0)
                                 << " instead of exiting";
  EXPECT_EQ(WEXITSTATUS(status), expectedCode);
  int frames = 0;
  for (const auto& e : fs::directory_iterator(dir / "frames")) {
    const std::string name = e.path().filename().string();
    // A temporary is hidden (".f_0003.png.tmp-..." or a staging folder): none may remain.
    EXPECT_NE(name[0], '.') << "temporary left behind: " << name;
    ++frames;
  }
  EXPECT_GT(frames, 0) << "the render was interrupted before writing any frame";
  EXPECT_LT(frames, 100000);
}

TEST(Signals, SigintExits130WithoutPartialFiles) { expectCleanInterruption(SIGINT, 130); }

TEST(Signals, SigtermExits143WithoutPartialFiles) { expectCleanInterruption(SIGTERM, 143); }

}  // namespace
