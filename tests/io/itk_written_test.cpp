// Files that only ITK itself writes here: a DICOM series (one file per slice, as scanners store
// them) and NIfTI files of voxel types that idvr does not read.
#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include <itkGDCMImageIO.h>
#include <itkImage.h>
#include <itkImageFileWriter.h>
#include <itkMetaDataObject.h>
#include <itkNiftiImageIO.h>
#include <itkRGBPixel.h>

#include "idvr/error.hpp"
#include "idvr/volume_io.hpp"
#include "io_test_helpers.hpp"

namespace idvr {
namespace {

namespace fs = std::filesystem;

constexpr int kWidth = 6, kHeight = 5, kSlices = 4;
constexpr double kSpacing[3] = {0.8, 0.7, 2.5};
constexpr double kOrigin[3] = {10.0, -20.0, 5.0};

std::int16_t dicomValue(int i, int j, int k) { return std::int16_t(-1000 + 100 * k + 10 * j + i); }

// A rotation by `degrees` about z (row, column): not symmetric, so a reader that takes the
// direction matrix transposed places the volume turned the other way.
using Direction = std::array<std::array<double, 3>, 3>;
Direction turnedAboutZ(double degrees) {
  const double c = std::cos(degrees * M_PI / 180.0), s = std::sin(degrees * M_PI / 180.0);
  return {{{c, -s, 0.0}, {s, c, 0.0}, {0.0, 0.0, 1.0}}};
}

void writeDicomSlice(const fs::path& file, int k, const std::string& seriesUid,
                     const Direction& direction = turnedAboutZ(0.0)) {
  using ImageType = itk::Image<std::int16_t, 3>;
  auto image = ImageType::New();
  ImageType::RegionType region;
  region.SetSize({kWidth, kHeight, 1});
  image->SetRegions(region);
  image->Allocate();
  ImageType::SpacingType spacing;
  ImageType::PointType origin;
  for (int axis = 0; axis < 3; ++axis) {
    spacing[axis] = kSpacing[axis];
    origin[axis] = kOrigin[axis];
  }
  ImageType::DirectionType cosines;
  for (int row = 0; row < 3; ++row)
    for (int column = 0; column < 3; ++column) cosines[row][column] = direction[row][column];
  // Slice k lies k spacings along the slice normal, the direction's third column.
  for (int row = 0; row < 3; ++row) origin[row] += k * kSpacing[2] * direction[row][2];
  image->SetSpacing(spacing);
  image->SetOrigin(origin);
  image->SetDirection(cosines);
  for (int j = 0; j < kHeight; ++j) {
    for (int i = 0; i < kWidth; ++i) image->SetPixel({i, j, 0}, dicomValue(i, j, k));
  }

  // One study and series for all slices, so that the reader sees one series of kSlices files.
  auto io = itk::GDCMImageIO::New();
  io->KeepOriginalUIDOn();
  itk::MetaDataDictionary& tags = image->GetMetaDataDictionary();
  itk::EncapsulateMetaData<std::string>(tags, "0008|0060", "CT");
  itk::EncapsulateMetaData<std::string>(tags, "0020|000d", "1.2.826.0.1.3680043.9.7777.1");
  itk::EncapsulateMetaData<std::string>(tags, "0020|000e", seriesUid);
  itk::EncapsulateMetaData<std::string>(tags, "0008|0018", seriesUid + "." + std::to_string(k + 1));
  itk::EncapsulateMetaData<std::string>(tags, "0020|0013", std::to_string(k + 1));

  auto writer = itk::ImageFileWriter<ImageType>::New();
  writer->SetImageIO(io);
  writer->SetFileName(file.string());
  writer->SetInput(image);
  writer->Update();
}

class ItkWritten : public iotest::TempFolderTest {};

TEST_F(ItkWritten, DicomSeriesReadsBackInPositionOrder) {
  // File names in reverse order of position: the reader must sort by position, not by name.
  for (int k = 0; k < kSlices; ++k) {
    writeDicomSlice(folder_ / ("img" + std::to_string(kSlices - k) + ".dcm"), k,
                    "1.2.826.0.1.3680043.9.7777.2");
  }
  const Volume volume = readVolume(folder_);
  ASSERT_EQ(volume.dims(), (std::array<int, 3>{kWidth, kHeight, kSlices}));
  ASSERT_EQ(volume.type(), VoxelType::Int16);
  for (int k = 0; k < kSlices; ++k) {
    for (int j = 0; j < kHeight; ++j) {
      for (int i = 0; i < kWidth; ++i) {
        ASSERT_EQ(volume.value(i, j, k), float(dicomValue(i, j, k))) << i << "," << j << "," << k;
      }
    }
  }
  glm::dmat4 expected(1.0);
  for (int axis = 0; axis < 3; ++axis) {
    expected[axis][axis] = kSpacing[axis];
    expected[3][axis] = kOrigin[axis];
  }
  iotest::expectMatricesNear(volume.grid().indexToWorld, expected, 1e-4);
  EXPECT_NEAR(volume.grid().spacing.z, 2.5, 1e-4);
  EXPECT_NE(describeVolume(folder_, volume).find("format: DICOM series"), std::string::npos);
}

// An oblique series: the placement is ITK's (column `axis` of the direction, times the spacing),
// so voxel (i, j, k) lies where ITK's TransformIndexToPhysicalPoint puts it.
TEST_F(ItkWritten, DicomSeriesKeepsAnObliqueDirection) {
  const Direction direction = turnedAboutZ(30.0);
  for (int k = 0; k < kSlices; ++k)
    writeDicomSlice(folder_ / ("img" + std::to_string(k) + ".dcm"), k,
                    "1.2.826.0.1.3680043.9.7777.4", direction);
  const Volume volume = readVolume(folder_);
  ASSERT_EQ(volume.dims(), (std::array<int, 3>{kWidth, kHeight, kSlices}));
  glm::dmat4 expected(1.0);
  for (int axis = 0; axis < 3; ++axis) {
    for (int row = 0; row < 3; ++row) expected[axis][row] = direction[row][axis] * kSpacing[axis];
    expected[3][axis] = kOrigin[axis];
  }
  iotest::expectMatricesNear(volume.grid().indexToWorld, expected, 1e-4);
  // Voxel (1, 0, 0) lies one x spacing along the rotated x axis: (cos 30, sin 30, 0) * 0.8.
  const glm::dvec3 p(volume.grid().indexToWorld * glm::dvec4(1, 0, 0, 1));
  EXPECT_NEAR(p.x - kOrigin[0], 0.8 * std::cos(M_PI / 6.0), 1e-4);
  EXPECT_NEAR(p.y - kOrigin[1], 0.8 * std::sin(M_PI / 6.0), 1e-4);
}

TEST_F(ItkWritten, DicomFolderWithTwoSeriesIsAnInputError) {
  writeDicomSlice(folder_ / "a1.dcm", 0, "1.2.826.0.1.3680043.9.7777.2");
  writeDicomSlice(folder_ / "a2.dcm", 1, "1.2.826.0.1.3680043.9.7777.2");
  writeDicomSlice(folder_ / "b1.dcm", 0, "1.2.826.0.1.3680043.9.7777.3");
  try {
    readVolume(folder_);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("2 DICOM series"), std::string::npos) << e.what();
  }
}

TEST_F(ItkWritten, BudgetAppliesToDicomSeries) {
  for (int k = 0; k < kSlices; ++k) {
    writeDicomSlice(folder_ / ("s" + std::to_string(k) + ".dcm"), k,
                    "1.2.826.0.1.3680043.9.7777.2");
  }
  VolumeReadOptions options;
  // The volume plus ITK's own copy of it.
  options.memoryBudgetBytes = 2 * kWidth * kHeight * kSlices * 2 - 1;
  EXPECT_THROW(readVolume(folder_, options), InputError);
  options.memoryBudgetBytes += 1;
  EXPECT_EQ(readVolume(folder_, options).dims()[2], kSlices);
}

template <typename Pixel>
fs::path writeNifti(const fs::path& file, Pixel value) {
  using ImageType = itk::Image<Pixel, 3>;
  auto image = ImageType::New();
  typename ImageType::RegionType region;
  region.SetSize({3, 3, 3});
  image->SetRegions(region);
  image->Allocate();
  image->FillBuffer(value);
  auto writer = itk::ImageFileWriter<ImageType>::New();
  writer->SetFileName(file.string());
  writer->SetImageIO(itk::NiftiImageIO::New());
  writer->SetInput(image);
  writer->Update();
  return file;
}

TEST_F(ItkWritten, Int32NiftiIsRejectedNamingTheType) {
  const auto path = writeNifti<std::int32_t>(folder_ / "int32.nii.gz", 70000);
  try {
    readVolume(path);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path.string());
    EXPECT_EQ(e.field(), "voxel type");
    EXPECT_NE(std::string(e.what()).find("voxel type int is not supported"), std::string::npos)
        << e.what();
  }
}

TEST_F(ItkWritten, RgbNiftiIsRejectedAsMultiComponent) {
  itk::RGBPixel<std::uint8_t> colour;
  colour.Set(10, 20, 30);
  const auto path = writeNifti(folder_ / "rgb.nii", colour);
  try {
    readVolume(path);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "pixel type");
    EXPECT_NE(std::string(e.what()).find("3 components"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace idvr
