// A .nii.gz is inflated once: the payload check keeps the voxels when ITK would return them as
// stored (volume_io_nifti.cpp, checkNiftiPayload), and ITK reads only the others. Either way a
// .nii.gz must read exactly as the same bytes uncompressed (.nii), which ITK reads itself.
#include <gtest/gtest.h>

#include <sys/resource.h>
#include <zlib.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "idvr/error.hpp"
#include "idvr/volume_io.hpp"
#include "io_test_helpers.hpp"

namespace idvr {
namespace {

namespace fs = std::filesystem;

std::string fileBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void writeBytes(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

void gzipTo(const fs::path& path, const std::string& bytes) {
  gzFile out = gzopen(path.c_str(), "wb");
  ASSERT_NE(out, nullptr) << path;
  EXPECT_EQ(gzwrite(out, bytes.data(), unsigned(bytes.size())), int(bytes.size()));
  EXPECT_EQ(gzclose(out), Z_OK);
}

std::string gunzip(const fs::path& path) {
  gzFile in = gzopen(path.c_str(), "rb");
  EXPECT_NE(in, nullptr) << path;
  std::string bytes;
  if (!in) return bytes;
  std::vector<char> chunk(1 << 20);
  int n;
  while ((n = gzread(in, chunk.data(), unsigned(chunk.size()))) > 0) bytes.append(chunk.data(), n);
  EXPECT_EQ(n, 0) << path;
  gzclose(in);
  return bytes;
}

// The same grid, type and voxel bytes.
void expectSameVolume(const Volume& a, const Volume& b, const std::string& what) {
  ASSERT_EQ(a.type(), b.type()) << what;
  ASSERT_EQ(a.dims(), b.dims()) << what;
  EXPECT_TRUE(a.grid().sameAs(b.grid())) << what;
  ASSERT_EQ(a.byteCount(), b.byteCount()) << what;
  EXPECT_EQ(std::memcmp(a.data<std::uint8_t>(), b.data<std::uint8_t>(), a.byteCount()), 0) << what;
}

Volume pattern(VoxelType type) {
  Volume volume(iotest::placedGrid({9, 6, 5}), type);
  for (std::size_t n = 0; n < volume.grid().voxelCount(); ++n)
    volume.setValueAt(n, type == VoxelType::Float32 ? float(std::sin(0.7 * double(n)) * 1e3)
                                                    : float((n * 37) % 200));
  return volume;
}

using NiftiGzip = iotest::TempFolderTest;

TEST_F(NiftiGzip, EveryVoxelTypeReadsAsItsUncompressedFile) {
  for (VoxelType type :
       {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16, VoxelType::Float32}) {
    const std::string name = "v" + std::to_string(int(type));
    const Volume written = pattern(type);
    writeVolume(folder_ / (name + ".nii"), written);
    gzipTo(folder_ / (name + ".nii.gz"), fileBytes(folder_ / (name + ".nii")));
    const Volume plain = readVolume(folder_ / (name + ".nii"));
    const Volume gzipped = readVolume(folder_ / (name + ".nii.gz"));
    expectSameVolume(plain, gzipped, name);
    expectSameVolume(written, gzipped, name + " against what was written");
  }
}

// scl_slope and scl_inter (header bytes 112 and 116) ask ITK to rescale the voxels: such a file
// is not read as stored, so it must read as its uncompressed copy does, scaled.
TEST_F(NiftiGzip, ScaledVoxelsAreLeftToItk) {
  const Volume written = pattern(VoxelType::Int16);
  writeVolume(folder_ / "stored.nii", written);
  std::string bytes = fileBytes(folder_ / "stored.nii");
  ASSERT_GT(bytes.size(), 352u);
  const float slope = 2.0f, intercept = 3.0f;
  std::memcpy(&bytes[112], &slope, 4);
  std::memcpy(&bytes[116], &intercept, 4);
  writeBytes(folder_ / "scaled.nii", bytes);
  gzipTo(folder_ / "scaled.nii.gz", bytes);
  const Volume plain = readVolume(folder_ / "scaled.nii");
  const Volume gzipped = readVolume(folder_ / "scaled.nii.gz");
  expectSameVolume(plain, gzipped, "scaled");
  // ITK applies the scaling, so the stored int16 would be the wrong answer.
  for (std::size_t n = 0; n < 8; ++n)
    EXPECT_EQ(gzipped.valueAt(n), slope * written.valueAt(n) + intercept) << "voxel " << n;
}

double peakRssMiB() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return double(usage.ru_maxrss) / 1024.0;  // Linux reports KiB
}

// A header that claims 2 GiB of voxels over a file of a few hundred bytes (within the default
// memory budget): the read fails on the short payload before the volume is allocated, whether the
// file is gzipped or not.
TEST_F(NiftiGzip, AShortPayloadFailsBeforeTheVolumeIsAllocated) {
  writeVolume(folder_ / "small.nii", pattern(VoxelType::UInt8));
  std::string bytes = fileBytes(folder_ / "small.nii");
  const std::int16_t dims[3] = {2048, 1024, 1024};
  std::memcpy(&bytes[42], dims, sizeof dims);
  writeBytes(folder_ / "claims.nii", bytes);
  gzipTo(folder_ / "claims.nii.gz", bytes);
  const double before = peakRssMiB();
  for (const char* name : {"claims.nii", "claims.nii.gz"}) {
    try {
      readVolume(folder_ / name);
      ADD_FAILURE() << name << ": no error";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "size") << e.what();
      EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
    }
  }
  EXPECT_LT(peakRssMiB() - before, 256.0) << "the 2 GiB volume was allocated";
}

TEST_F(NiftiGzip, RealVolumesReadAsTheirUncompressedFiles) {
  std::vector<fs::path> files;
  for (const char* name :
       {"ct-head/ct_head.nii.gz", "brats/t1c.nii.gz", "brats/segmentation.nii.gz",
        "abdomen-ct/ct.nii.gz", "abdomen-ct/segmentation.nii.gz"})
    files.push_back(iotest::dataDir() / name);
  files.push_back("/usr/share/mricron/templates/ch2.nii.gz");
  files.push_back("/usr/share/mricron/templates/aal.nii.gz");
  int compared = 0;
  for (const fs::path& file : files) {
    if (!fs::exists(file)) continue;
    const fs::path plainPath = folder_ / (file.stem().string());  // x.nii.gz -> x.nii
    writeBytes(plainPath, gunzip(file));
    expectSameVolume(readVolume(plainPath), readVolume(file), file.string());
    fs::remove(plainPath);
    ++compared;
  }
  if (compared == 0) GTEST_SKIP() << "none of the real volumes is present";
}

}  // namespace
}  // namespace idvr
