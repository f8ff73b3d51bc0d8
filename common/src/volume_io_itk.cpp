// Volumes through ITK: NIfTI, NRRD, MetaImage and DICOM. The header is read first and checked
// against the limits; only then are the voxels read, straight into the Volume's buffer when the
// file's component type is one of ours.
#include <climits>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>

#include <itkGDCMImageIO.h>
#include <itkGDCMSeriesFileNames.h>
#include <itkImage.h>
#include <itkImageFileWriter.h>
#include <itkImageIOBase.h>
#include <itkImageSeriesReader.h>
#include <itkMetaImageIO.h>
#include <itkNiftiImageIO.h>
#include <itkNrrdImageIO.h>

#include <NrrdIO.h>  // ITK's own copy of teem's nrrd reader (symbols prefixed itk_)

#include "idvr/error.hpp"
#include "volume_io_detail.hpp"

namespace fs = std::filesystem;

namespace idvr::detail {

namespace {

using Component = itk::IOComponentEnum;

void quietItk() {
  // ITK prints warnings (e.g. about NIfTI qform/sform disagreements) to stderr; our callers
  // report problems through InputError instead.
  static std::once_flag once;
  std::call_once(once, [] { itk::Object::GlobalWarningDisplayOff(); });
}

// ITK descriptions start with "itk::ERROR: NrrdImageIO(0x...): " and libraries like teem add a
// trace of nested calls; keep ITK's summary and the innermost cause.
std::string itkMessage(const itk::ExceptionObject& e) {
  std::vector<std::string> lines;
  std::istringstream text(e.GetDescription());
  for (std::string line; std::getline(text, line);) {
    while (!line.empty() && (line.back() == ' ' || line.back() == '\r')) line.pop_back();
    if (!line.empty()) lines.push_back(line);
  }
  if (lines.empty()) return "ITK could not read it";
  auto stripPrefix = [](std::string line) {
    if (line.rfind("itk::ERROR", 0) == 0 || line.rfind("ITK ERROR", 0) == 0) {
      const std::size_t end = line.find("): ");
      if (end != std::string::npos) line = line.substr(end + 3);
    }
    if (line.rfind("[", 0) == 0) {  // "[nrrd] function: cause"
      const std::size_t end = line.find(": ");
      if (end != std::string::npos) line = line.substr(end + 2);
    }
    return line;
  };
  std::string message = stripPrefix(lines.front());
  if (lines.size() > 1) {
    if (!message.empty() && message.back() == ':') message.pop_back();
    message += ": " + stripPrefix(lines.back());
  }
  return message;
}

template <typename Body>
auto withItkErrors(const fs::path& file, Body&& body) {
  try {
    return body();
  } catch (const itk::ExceptionObject& e) {
    throw InputError(file.string(), "", itkMessage(e));
  }
}

// The candidates in a fixed order, rather than ITK's factory registry, so that the set of formats
// does not depend on which ITK modules happen to register themselves at link time.
std::vector<itk::ImageIOBase::Pointer> candidateIOs() {
  return {itk::NiftiImageIO::New().GetPointer(), itk::NrrdImageIO::New().GetPointer(),
          itk::MetaImageIO::New().GetPointer(), itk::GDCMImageIO::New().GetPointer()};
}

// Where the file's voxels go and what they become. Empty when the type is not supported.
std::optional<VoxelType> targetType(Component component) {
  switch (component) {
    case Component::UCHAR: return VoxelType::UInt8;
    case Component::CHAR: return VoxelType::Int16;  // int8 widened
    case Component::SHORT: return VoxelType::Int16;
    case Component::USHORT: return VoxelType::UInt16;
    case Component::FLOAT: return VoxelType::Float32;
    case Component::DOUBLE: return VoxelType::Float32;  // narrowed
    default: return std::nullopt;
  }
}

bool storedAsIs(Component component) {
  return component == Component::UCHAR || component == Component::SHORT ||
         component == Component::USHORT || component == Component::FLOAT;
}

// The NIfTI datatype code of a component stored as is (0 for any other).
int niftiDatatypeOf(Component component) {
  switch (component) {
    case Component::UCHAR: return 2;
    case Component::SHORT: return 4;
    case Component::USHORT: return 512;
    case Component::FLOAT: return 16;
    default: return 0;
  }
}

void requireScalarSupported(const fs::path& file, const itk::ImageIOBase& io) {
  if (io.GetNumberOfComponents() != 1 || io.GetPixelType() != itk::IOPixelEnum::SCALAR) {
    throw InputError(file.string(), "pixel type",
                     std::string("pixels of type ") +
                         itk::ImageIOBase::GetPixelTypeAsString(io.GetPixelType()) + " with " +
                         std::to_string(io.GetNumberOfComponents()) +
                         " components are not supported; only scalar volumes are");
  }
  if (!targetType(io.GetComponentType())) {
    throw InputError(file.string(), "voxel type",
                     "voxel type " +
                         itk::ImageIOBase::GetComponentTypeAsString(io.GetComponentType()) +
                         " is not supported; supported: uint8, int8 (read as int16), int16, "
                         "uint16, float32, float64 (read as float32)");
  }
}

struct HeaderGeometry {
  std::array<int, 3> dims{1, 1, 1};
  std::array<std::uint64_t, 3> claimedDims{1, 1, 1};
  glm::dvec3 spacing{1.0};
  glm::dvec3 origin{0.0};
  glm::dmat3 direction{1.0};  // column c = direction of index axis c
};

// Geometry from an ImageIO header. 2-D images become one slice (z = 1); trailing axes of size 1
// (NIfTI's 4-D files with one time point) are dropped; anything else beyond 3-D is an error.
HeaderGeometry headerGeometry(const fs::path& file, const itk::ImageIOBase& io) {
  const unsigned n = io.GetNumberOfDimensions();
  if (n < 2) {
    throw InputError(file.string(), "dimensions",
                     std::to_string(n) + "-D images are not supported; expected 2-D or 3-D");
  }
  for (unsigned axis = 3; axis < n; ++axis) {
    if (io.GetDimensions(axis) != 1) {
      throw InputError(file.string(), "dimensions",
                       std::to_string(n) + "-D image with " +
                           std::to_string(io.GetDimensions(axis)) + " samples on axis " +
                           std::to_string(axis) + " is not supported; only 3-D volumes are");
    }
  }
  HeaderGeometry g;
  const unsigned used = std::min(n, 3u);
  for (unsigned axis = 0; axis < used; ++axis) {
    g.claimedDims[axis] = io.GetDimensions(axis);
    // Clamped only so that it fits an int; checkClaim rejects anything above maxDimension.
    g.dims[axis] = int(std::min<std::uint64_t>(g.claimedDims[axis], INT_MAX));
    g.spacing[axis] = io.GetSpacing(axis);
    g.origin[axis] = io.GetOrigin(axis);
    const std::vector<double> column = io.GetDirection(axis);
    for (unsigned row = 0; row < used && row < column.size(); ++row) {
      g.direction[axis][row] = column[row];
    }
  }
  return g;
}

template <typename From, typename To>
void convertInto(const std::vector<std::uint8_t>& source, To* target, std::size_t count) {
  const From* from = reinterpret_cast<const From*>(source.data());
  for (std::size_t n = 0; n < count; ++n) target[n] = To(from[n]);
}

template <typename T>
void readSeriesInto(const std::vector<std::string>& files, itk::GDCMImageIO* io, Volume& volume,
                    HeaderGeometry& geometry) {
  using ImageType = itk::Image<T, 3>;
  auto reader = itk::ImageSeriesReader<ImageType>::New();
  reader->SetImageIO(io);
  reader->SetFileNames(files);
  reader->Update();
  ImageType* image = reader->GetOutput();
  const auto size = image->GetLargestPossibleRegion().GetSize();
  for (int axis = 0; axis < 3; ++axis) {
    if (int(size[axis]) != volume.dims()[axis]) {
      throw InputError(files.front(), "dimensions",
                       "the series has " + std::to_string(size[axis]) + " samples on axis " +
                           std::to_string(axis) + " but its first slice promised " +
                           std::to_string(volume.dims()[axis]));
    }
    geometry.spacing[axis] = image->GetSpacing()[axis];
    geometry.origin[axis] = image->GetOrigin()[axis];
    for (int row = 0; row < 3; ++row) {
      geometry.direction[axis][row] = image->GetDirection()[row][axis];
    }
  }
  std::memcpy(volume.data<std::uint8_t>(), image->GetBufferPointer(), volume.byteCount());
}

// The voxels of a NRRD file, read by teem directly rather than by NrrdImageIO::Read. ITK 5.2's
// Read leaks its Nrrd and the biff error text whenever teem fails while reading voxels (a short,
// damaged or missing data file, a bad attached payload); here both are freed on every path. The
// header has already been read by ITK, which decided the geometry and the component type.
void readNrrdVoxels(const fs::path& path, void* target, std::uint64_t elements,
                    std::uint64_t elementSize) {
  Nrrd* nrrd = nrrdNew();
  if (nrrd == nullptr) throw InputError(path.string(), "", "out of memory reading the voxels");
  if (nrrdLoad(nrrd, path.c_str(), nullptr) != 0) {
    char* error = biffGetDone(NRRD);
    std::string cause = error != nullptr ? error : "teem could not read the voxels";
    std::free(error);
    nrrdNuke(nrrd);
    // teem's trace of nested calls: keep the innermost cause, as itkMessage does.
    while (!cause.empty() && (cause.back() == '\n' || cause.back() == ' ')) cause.pop_back();
    const std::size_t lastLine = cause.rfind('\n');
    if (lastLine != std::string::npos) cause = cause.substr(lastLine + 1);
    if (cause.rfind("[", 0) == 0) {  // "[nrrd] function: cause"
      const std::size_t end = cause.find(": ");
      if (end != std::string::npos) cause = cause.substr(end + 2);
    }
    throw InputError(path.string(), "data", "cannot read the voxels: " + cause);
  }
  const std::uint64_t got = nrrdElementNumber(nrrd), size = nrrdElementSize(nrrd);
  if (got != elements || size != elementSize || nrrd->data == nullptr) {
    nrrdNuke(nrrd);
    throw InputError(path.string(), "data",
                     "teem read " + std::to_string(got) + " values of " + std::to_string(size) +
                         " bytes where the header promised " + std::to_string(elements) + " of " +
                         std::to_string(elementSize));
  }
  std::memcpy(target, nrrd->data, elements * elementSize);
  nrrdNuke(nrrd);
}

}  // namespace

Volume readItkFile(const fs::path& path, const VolumeReadOptions& options) {
  quietItk();
  return withItkErrors(path, [&] {
    itk::ImageIOBase::Pointer io;
    for (auto& candidate : candidateIOs()) {
      if (candidate->CanReadFile(path.c_str())) {
        io = candidate;
        break;
      }
    }
    if (!io) {
      const std::string ext = lowerExtension(path);
      const bool knownExtension = ext == ".nii" || ext == ".nii.gz" || ext == ".nrrd" ||
                                  ext == ".nhdr" || ext == ".mha" || ext == ".mhd";
      throw InputError(path.string(), "",
                       knownExtension ? "not a valid " + ext + " file (damaged or truncated header)"
                                      : std::string("not a volume format that idvr reads; ") +
                                            supportedFormatsText());
    }
    const bool nrrd = dynamic_cast<itk::NrrdImageIO*>(io.GetPointer()) != nullptr;
    const bool nifti = dynamic_cast<itk::NiftiImageIO*>(io.GetPointer()) != nullptr;
    const bool meta = dynamic_cast<itk::MetaImageIO*>(io.GetPointer()) != nullptr;
    if (nrrd) checkNrrdDataFilesExist(path);
    // ITK's NIfTI reader aborts the process on a non-finite qform or sform (vnl), and MetaIO
    // misreports every field it cannot parse: their headers are checked here first.
    std::optional<NiftiPayload> niftiPayload;
    if (nifti) niftiPayload = checkNiftiHeader(path);
    if (meta) checkMetaImage(path, options.maxDimension);
    io->SetFileName(path.string());
    if (meta) {
      try {
        io->ReadImageInformation();
      } catch (const itk::ExceptionObject&) {
        // MetaIO's only reason is "File cannot be read ... <strerror of a stale errno>", though
        // the file exists; what checkMetaImage does not foresee gets an honest message instead.
        throw InputError(path.string(), "",
                         "MetaIO could not parse the MetaImage header (it gives no reason)");
      }
    } else {
      io->ReadImageInformation();
    }
    requireScalarSupported(path, *io);
    if (nrrd) checkNrrdSpacings(path);
    HeaderGeometry g = headerGeometry(path, *io);

    const Component component = io->GetComponentType();
    const VoxelType type = *targetType(component);
    VolumeClaim claim;
    claim.dims = g.claimedDims;
    claim.type = type;
    // Scalar (requireScalarSupported) and at most 3-D beyond axes of size 1 (headerGeometry).
    const std::uint64_t elements = g.claimedDims[0] * g.claimedDims[1] * g.claimedDims[2];
    const std::uint64_t fileVoxelBytes = elements * io->GetComponentSize();
    if (!storedAsIs(component)) claim.extraBytes = fileVoxelBytes;
    checkClaim(path, claim, options);
    // What can be known about the data files is checked first, for messages that name the
    // field; readNrrdVoxels catches the rest without ITK's leak.
    if (nrrd) checkNrrdDataFiles(path, elements, io->GetComponentSize());
    // A .nii.gz whose payload ITK would return as stored is inflated once, by the check, straight
    // into the volume (checkNiftiPayload); any other file the check only measures before the
    // volume is allocated, and ITK reads it.
    const bool inflateIntoVolume =
        niftiPayload && niftiPayload->asStored && storedAsIs(component) &&
        niftiDatatypeOf(component) == niftiPayload->datatype && niftiPayload->voxels == elements &&
        niftiPayload->voxelBytes == io->GetComponentSize() && niftiPayloadMayInflate(*niftiPayload);
    if (niftiPayload && !inflateIntoVolume) checkNiftiPayload(path, *niftiPayload);

    Volume volume(makeGrid(path, g.dims, g.spacing, g.origin, g.direction), type);
    const bool voxelsRead =
        inflateIntoVolume && checkNiftiPayload(path, *niftiPayload, volume.data<std::uint8_t>());
    const unsigned n = io->GetNumberOfDimensions();
    itk::ImageIORegion region(n);
    for (unsigned axis = 0; axis < n; ++axis) {
      region.SetIndex(axis, 0);
      region.SetSize(axis, axis < 3 ? g.claimedDims[axis] : 1);
    }
    io->SetIORegion(region);
    auto readInto = [&](void* target) {
      if (nrrd) {
        readNrrdVoxels(path, target, elements, io->GetComponentSize());
      } else {
        io->Read(target);
      }
    };
    if (voxelsRead) {
      // the check's inflation filled the volume
    } else if (storedAsIs(component)) {
      readInto(volume.data<std::uint8_t>());
    } else {
      std::vector<std::uint8_t> fileVoxels(fileVoxelBytes);
      readInto(fileVoxels.data());
      const std::size_t count = volume.grid().voxelCount();
      if (component == Component::CHAR) {
        convertInto<std::int8_t>(fileVoxels, volume.data<std::int16_t>(), count);
      } else {
        convertInto<double>(fileVoxels, volume.data<float>(), count);
      }
    }
    return volume;
  });
}

bool folderHasDicomSeries(const fs::path& folder) {
  quietItk();
  try {
    auto names = itk::GDCMSeriesFileNames::New();
    names->SetDirectory(folder.string());
    return !names->GetSeriesUIDs().empty();
  } catch (const itk::ExceptionObject&) {
    return false;
  }
}

Volume readDicomSeries(const fs::path& folder, const VolumeReadOptions& options) {
  quietItk();
  return withItkErrors(folder, [&] {
    auto names = itk::GDCMSeriesFileNames::New();
    names->SetDirectory(folder.string());
    const std::vector<std::string> uids = names->GetSeriesUIDs();
    if (uids.empty()) throw InputError(folder.string(), "", "the folder holds no DICOM series");
    if (uids.size() > 1) {
      throw InputError(folder.string(), "series",
                       "the folder holds " + std::to_string(uids.size()) + " DICOM series (first " +
                           uids[0] + "); give a folder with one series");
    }
    const std::vector<std::string> files = names->GetFileNames(uids[0]);
    if (files.empty()) throw InputError(folder.string(), "", "the DICOM series has no files");

    auto io = itk::GDCMImageIO::New();
    io->SetFileName(files.front());
    io->ReadImageInformation();
    requireScalarSupported(files.front(), *io);
    HeaderGeometry g = headerGeometry(files.front(), *io);
    if (files.size() > 1) {
      if (g.claimedDims[2] != 1) {
        throw InputError(files.front(), "dimensions",
                         "a series of multi-frame DICOM files is not supported");
      }
      g.claimedDims[2] = files.size();
      g.dims[2] = int(std::min<std::size_t>(files.size(), INT_MAX));
    }
    const VoxelType type = *targetType(io->GetComponentType());
    VolumeClaim claim;
    claim.dims = g.claimedDims;
    claim.type = type;
    // The series reader fills an ITK image of the target type, which is then copied.
    claim.extraBytes = g.claimedDims[0] * g.claimedDims[1] * g.claimedDims[2] * voxelSize(type);
    checkClaim(folder, claim, options);

    Grid provisional;
    provisional.dims = g.dims;
    Volume volume(provisional, type);
    switch (type) {
      case VoxelType::UInt8: readSeriesInto<std::uint8_t>(files, io, volume, g); break;
      case VoxelType::Int16: readSeriesInto<std::int16_t>(files, io, volume, g); break;
      case VoxelType::UInt16: readSeriesInto<std::uint16_t>(files, io, volume, g); break;
      case VoxelType::Float32: readSeriesInto<float>(files, io, volume, g); break;
    }
    volume.grid() = makeGrid(folder, g.dims, g.spacing, g.origin, g.direction);
    return volume;
  });
}

namespace {

template <typename T>
void writeWithItk(const fs::path& staged, const Volume& volume, itk::ImageIOBase* io,
                  bool compress) {
  using ImageType = itk::Image<T, 3>;
  const Grid& grid = volume.grid();
  auto image = ImageType::New();
  typename ImageType::RegionType region;
  typename ImageType::SpacingType spacing;
  typename ImageType::PointType origin;
  typename ImageType::DirectionType direction;
  for (int axis = 0; axis < 3; ++axis) {
    region.SetIndex(axis, 0);
    region.SetSize(axis, grid.dims[axis]);
    const glm::dvec3 column(grid.indexToWorld[axis]);
    spacing[axis] = glm::length(column);
    origin[axis] = grid.indexToWorld[3][axis];
    for (int row = 0; row < 3; ++row) direction[row][axis] = column[row] / spacing[axis];
  }
  image->SetRegions(region);
  image->SetSpacing(spacing);
  image->SetOrigin(origin);
  image->SetDirection(direction);
  // The image borrows the volume's voxels; ITK only reads them.
  image->GetPixelContainer()->SetImportPointer(const_cast<T*>(volume.data<T>()), grid.voxelCount(),
                                               false);
  auto writer = itk::ImageFileWriter<ImageType>::New();
  writer->SetImageIO(io);
  writer->SetFileName(staged.string());
  writer->SetInput(image);
  writer->SetUseCompression(compress);
  writer->Update();
}

// ITK's NIfTI and MetaImage writers report success when a write is cut short (a full disk, a
// file size limit), leaving a truncated file (teem, for NRRD, notices). So the staged file counts
// as written only once its header reads back and its payload holds every voxel (the readers'
// own checks), and a compressed file only once its stream inflates to its end. InputError naming
// `target` otherwise.
void checkWritten(const fs::path& target, const fs::path& staged, const std::string& ext) {
  auto incomplete = [&](const std::string& why) {
    throw InputError(target.string(), "",
                     "cannot write: the file written is incomplete (" + why +
                         "); is the disk full, or a file size limit reached?");
  };
  try {
    if (ext == ".nii" || ext == ".nii.gz") {
      const std::optional<NiftiPayload> payload = checkNiftiHeader(staged);
      if (!payload) incomplete("its header does not read back");
      checkNiftiPayload(staged, *payload);
    } else if (ext == ".mha" || ext == ".mhd") {
      checkMetaImage(staged, INT_MAX);
    }
  } catch (const InputError& e) {
    if (e.file() == target.string()) throw;
    incomplete((e.field().empty() ? "" : e.field() + ": ") + e.message());
  }
  std::uint64_t start = 0;
  if (ext == ".mha") {  // the zlib stream follows the header's last line
    std::ifstream in(staged, std::ios::binary);
    std::string head(4096, '\0');
    in.read(head.data(), std::streamsize(head.size()));
    head.resize(std::size_t(in.gcount()));
    const std::size_t line = head.find("ElementDataFile");
    const std::size_t end = line == std::string::npos ? line : head.find('\n', line);
    if (end == std::string::npos) incomplete("its header does not read back");
    start = end + 1;
  } else if (ext != ".nii.gz") {
    return;
  }
  std::ifstream in(staged, std::ios::binary);
  in.seekg(std::streamoff(start));
  std::string cause;
  if (!compressedStreamEnds(in, cause)) incomplete(cause);
}

}  // namespace

void writeItkFile(const fs::path& path, const Volume& volume) {
  quietItk();
  const Grid& grid = volume.grid();
  for (int axis = 0; axis < 3; ++axis) {
    const double length = glm::length(glm::dvec3(grid.indexToWorld[axis]));
    if (!(length > 0.0) || std::abs(length - grid.spacing[axis]) > 1e-6 * grid.spacing[axis]) {
      throw InputError(path.string(), "spacing",
                       "the grid's spacing on axis " + std::to_string(axis) + " (" +
                           std::to_string(grid.spacing[axis]) +
                           ") disagrees with its index-to-world transform (" +
                           std::to_string(length) + ")");
    }
  }
  const std::string ext = lowerExtension(path);
  itk::ImageIOBase::Pointer io;
  if (ext == ".nii" || ext == ".nii.gz") io = itk::NiftiImageIO::New().GetPointer();
  if (ext == ".nrrd" || ext == ".nhdr") io = itk::NrrdImageIO::New().GetPointer();
  if (ext == ".mha" || ext == ".mhd") io = itk::MetaImageIO::New().GetPointer();
  if (!io) throw InputError(path.string(), "", "not a format that ITK writes here");
  // Single-file formats are compressed; detached headers keep a plain .raw beside them so that
  // other tools can read the data file directly.
  const bool compress = ext == ".nrrd" || ext == ".mha";
  writeAtomically(path, [&](const fs::path& staged) {
    withItkErrors(path, [&] {
      switch (volume.type()) {
        case VoxelType::UInt8: writeWithItk<std::uint8_t>(staged, volume, io, compress); break;
        case VoxelType::Int16: writeWithItk<std::int16_t>(staged, volume, io, compress); break;
        case VoxelType::UInt16: writeWithItk<std::uint16_t>(staged, volume, io, compress); break;
        case VoxelType::Float32: writeWithItk<float>(staged, volume, io, compress); break;
      }
    });
    checkWritten(path, staged, ext);
  });
}

}  // namespace idvr::detail
