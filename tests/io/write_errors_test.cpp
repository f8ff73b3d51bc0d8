// A volume write that fails late (a full disk, a file size limit) is an InputError naming the
// file, and leaves nothing behind: no output, no data file of a detached header, no staging folder.
// ITK's writers do not all notice a short write themselves.
#include <gtest/gtest.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "idvr/error.hpp"
#include "idvr/volume_io.hpp"
#include "io_test_helpers.hpp"
#include "support/test_support.hpp"

namespace idvr {
namespace {

namespace fs = std::filesystem;

using WriteErrors = iotest::TempFolderTest;

std::vector<std::string> entriesOf(const fs::path& folder) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(folder))
    names.push_back(entry.path().filename().string());
  return names;
}

// Every format writeVolume writes, under a file size limit of 1 KiB: a 32^3 float32 volume of
// noise (128 KiB, and no smaller compressed) cannot be written whole.
TEST_F(WriteErrors, AVolumeWriteCutShortIsAnErrorAndLeavesNoFile) {
  Grid grid;
  grid.dims = {32, 32, 32};
  Volume volume(grid, VoxelType::Float32);
  std::uint32_t state = 12345u;
  for (std::size_t n = 0; n < grid.voxelCount(); ++n) {
    state = state * 1664525u + 1013904223u;
    volume.setValueAt(n, float(state >> 8) / float(1u << 24));
  }
  const std::vector<std::string> names = {"cut.nii", "cut.nii.gz", "cut.nrrd", "cut.nhdr",
                                          "cut.mha", "cut.mhd",    "cut.raw"};
  std::optional<test::FileSizeLimit> limit(std::in_place, 1024);
  ASSERT_TRUE(limit->active());
  struct Outcome {
    std::string name, error;
    bool inputError = false, namesTheFile = false;
  };
  std::vector<Outcome> outcomes;
  for (const std::string& name : names) {
    Outcome outcome{name, "", false, false};
    try {
      writeVolume(folder_ / name, volume);
    } catch (const InputError& e) {
      outcome.inputError = true;
      outcome.namesTheFile = e.file() == (folder_ / name).string();
      outcome.error = e.what();
    } catch (const std::exception& e) {
      outcome.error = std::string("not an InputError: ") + e.what();
    }
    outcomes.push_back(outcome);
  }
  limit.reset();

  for (const Outcome& o : outcomes) {
    SCOPED_TRACE(o.name);
    EXPECT_TRUE(o.inputError) << "written under a 1 KiB limit, or: " << o.error;
    EXPECT_TRUE(o.namesTheFile) << o.error;
    EXPECT_EQ(o.error.find('\n'), std::string::npos) << o.error;
  }
  const std::vector<std::string> left = entriesOf(folder_);
  EXPECT_TRUE(left.empty()) << left.size() << " left, the first " << left.front();

  // Without the limit the same writes succeed and read back.
  for (const std::string& name : names) {
    SCOPED_TRACE(name);
    writeVolume(folder_ / name, volume);
    if (name == "cut.raw") continue;
    EXPECT_EQ(readVolume(folder_ / name).valueAt(grid.voxelCount() - 1),
              volume.valueAt(grid.voxelCount() - 1));
  }
}

}  // namespace
}  // namespace idvr
