// `idvr info`, `idvr phantom`, `idvr compare`, `idvr version`.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_support.hpp"
#include "commands.hpp"
#include "idvr/error.hpp"
#include "idvr/image.hpp"
#include "idvr/phantom.hpp"
#include "idvr/render.hpp"
#include "idvr/volume_io.hpp"
#include "output_files.hpp"
#include "raw_layout_options.hpp"

#ifndef IDVR_VERSION
#error "IDVR_VERSION must be defined by the build (cli/CMakeLists.txt)"
#endif

namespace idvr::cli {

namespace fs = std::filesystem;

namespace {

// ---- info ----------------------------------------------------------------------------------

struct InfoOptions {
  std::string volume;
  RawLayoutOptions raw;
};

int runInfo(const InfoOptions& o) {
  VolumeReadOptions read;
  read.raw = rawLayoutFrom(o.raw, o.volume, read.maxDimension);
  try {
    const Volume volume = readVolume(o.volume, read);
    std::fputs(describeVolume(o.volume, volume).c_str(), stdout);
  } catch (const NonFiniteVoxelsError& e) {
    // Describing the volume is the point of `info`, so NaN voxels (the masked background of
    // many MR maps) do not stop it: it describes the volume as a scene that replaces them reads
    // it, and says so.
    read.nonFinite = NonFinitePolicy::Replace;
    const Volume volume = readVolume(o.volume, read);
    std::fputs(describeVolume(o.volume, volume).c_str(), stdout);
    std::printf(
        "non-finite voxels: %s; described with NaN as 0 and +Inf and -Inf as the largest "
        "and smallest finite voxel, as a scene reads it with \"non_finite\": \"replace\" "
        "(without it, a scene refuses the volume)\n",
        e.describe().c_str());
  }
  return kExitOk;
}

Command makeInfo(CLI::App& parent) {
  auto options = std::make_shared<InfoOptions>();
  InfoOptions& o = *options;
  CLI::App* app = parent.add_subcommand(
      "info", "Describe a volume: format, dimensions, voxel type, spacing, range, placement");
  app->footer(
      "Formats: .nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd, a DICOM folder, a folder of PNG/TIFF "
      "slices or a printf pattern (slice%04d.png), and .raw with --raw-dims/--raw-type.");
  app->add_option("volume", o.volume, "Volume file, folder or slice pattern")
      ->required()
      ->check(nonEmpty());
  addRawLayoutOptions(app, o.raw, "VOLUME");
  return {app, [options] { return runInfo(*options); }};
}

// ---- phantom -------------------------------------------------------------------------------

struct PhantomOptions {
  std::string kind;
  std::string output;
  int size = 64;
};

int runPhantom(const PhantomOptions& o) {
  requireVolumeExtension(o.output, "--output");
  requireWritableFolder(o.output, "--output");
  std::vector<std::pair<std::string, Volume>> volumes;
  try {
    volumes = makeNamedPhantom(o.kind, o.size);
  } catch (const InputError& e) {
    // The library names its parameters; here they are the argument and the option.
    throw InputError(e.file(), e.field() == "size" ? "--size" : e.field(), e.message());
  }
  std::vector<fs::path> paths;
  for (const auto& named : volumes) {
    paths.push_back(volumes.size() == 1 ? fs::path(o.output) : suffixedPath(o.output, named.first));
    requireNotFolder(paths.back(), "--output");
  }
  // Staged and renamed into place together: a kind with several volumes (spheres: field and
  // labels) leaves all of them or none.
  throwIfInterrupted();
  {
    WritingSection writing;
    StagedOutputs outputs;
    for (std::size_t i = 0; i < volumes.size(); ++i)
      outputs.addVolume(paths[i], "--output", volumes[i].second);
    outputs.commit();
  }
  for (std::size_t i = 0; i < paths.size(); ++i) {
    const fs::path& path = paths[i];
    // A raw file has no header: what reading it back takes.
    if (isRawPath(path)) {
      const Volume& v = volumes[i].second;
      RawLayout layout;
      layout.dims = v.dims();
      layout.type = v.type();
      layout.spacing = v.grid().spacing;
      std::printf("%s (raw, no header: read it with %s)\n", path.string().c_str(),
                  rawLayoutArguments(layout).c_str());
    } else {
      std::printf("%s\n", path.string().c_str());
    }
  }
  throwIfInterrupted();
  return kExitOk;
}

Command makePhantom(CLI::App& parent) {
  auto options = std::make_shared<PhantomOptions>();
  PhantomOptions& o = *options;
  CLI::App* app = parent.add_subcommand("phantom", "Write a procedural test volume");
  app->footer(
      "Kinds: spheres (field + labels), slab (field), swirl (pressure + moisture).\n"
      "A kind with one volume is written to FILE; with several, each goes to FILE's stem + '_' + "
      "name + extension (s.nii.gz -> s_field.nii.gz, s_labels.nii.gz). The written paths are "
      "printed, one a line.");
  app->add_option("kind", o.kind, "spheres, slab or swirl")->required();
  app->add_option("-o,--output", o.output, "Output volume: .nii, .nii.gz, .nrrd, .mha, .raw, ...")
      ->required()
      ->check(nonEmpty());
  app->add_option("--size", o.size, "Grid side N (an N^3 volume)")
      ->capture_default_str()
      ->transform(decimalInteger());
  return {app, [options] { return runPhantom(*options); }};
}

// ---- compare -------------------------------------------------------------------------------

struct CompareOptions {
  std::string a, b;
  double threshold = 1.0 / 255.0;
  std::string diff;
};

int runCompare(const CompareOptions& o) {
  requireFinite(o.threshold, "--threshold");
  if (o.threshold < 0.0) throw InputError("", "--threshold", "threshold must not be negative");
  if (!o.diff.empty()) {
    requireImageExtension(o.diff, "--diff");
    requireWritableFolder(o.diff, "--diff");
    for (const std::string& input : {o.a, o.b})
      if (wouldOverwrite(o.diff, input))
        throw InputError(o.diff, "--diff",
                         "names the image '" + input +
                             "' that is compared; write the difference to another file");
    requireImageLibrary(o.diff);
  }
  const Image a = readImage(o.a);
  const Image b = readImage(o.b);
  if (a.width() != b.width() || a.height() != b.height())
    throw InputError(o.b, "",
                     "size " + std::to_string(b.width()) + "x" + std::to_string(b.height()) +
                         " differs from " + o.a + " (" + std::to_string(a.width()) + "x" +
                         std::to_string(a.height()) + ")");
  const ImageDifference d = compareImages(a, b, o.threshold);
  if (!o.diff.empty()) {
    WritingSection writing;
    StagedOutputs outputs;
    outputs.addImage(o.diff, "--diff", differenceImage(a, b));
    outputs.commit();
  }
  nlohmann::json j;
  j["a"] = o.a;
  j["b"] = o.b;
  j["width"] = a.width();
  j["height"] = a.height();
  j["threshold"] = o.threshold;
  j["max_abs_error"] = d.maxAbsError;
  j["rmse"] = d.rmse;
  // JSON has no infinity; identical images report null.
  j["psnr"] = std::isfinite(d.psnr) ? nlohmann::json(d.psnr) : nlohmann::json(nullptr);
  j["mean_signed_error"] = d.meanSignedError;
  j["fraction_above"] = d.fractionAbove;
  std::printf("%s\n", j.dump().c_str());
  throwIfInterrupted();
  return d.fractionAbove > 0.0 ? 1 : kExitOk;
}

Command makeCompare(CLI::App& parent) {
  auto options = std::make_shared<CompareOptions>();
  CompareOptions& o = *options;
  CLI::App* app =
      parent.add_subcommand("compare", "Compare two images and print the metrics as JSON");
  app->footer(
      "Exit codes: 0 when no pixel's largest channel error exceeds the threshold, 1 when some "
      "does, 2 on bad input (unreadable file, different sizes). psnr is null for identical "
      "images.");
  app->add_option("a", o.a, "First image (the expected one)")->required()->check(nonEmpty());
  app->add_option("b", o.b, "Second image")->required()->check(nonEmpty());
  app->add_option("--threshold", o.threshold, "Per-pixel error threshold (default 1/255)")
      ->transform(decimalNumber());
  app->add_option("--diff", o.diff, "Write |b - a| x 10 to this image")->check(nonEmpty());
  return {app, [options] { return runCompare(*options); }};
}

// ---- version -------------------------------------------------------------------------------

Command makeVersion(CLI::App& parent) {
  CLI::App* app = parent.add_subcommand("version", "Print the version and the rendering backend");
  return {app, [] {
            std::printf("idvr %s (backend: %s)\n", IDVR_VERSION, backendName());
            return kExitOk;
          }};
}

}  // namespace

Command addInfoCommand(CLI::App& parent) { return makeInfo(parent); }
Command addPhantomCommand(CLI::App& parent) { return makePhantom(parent); }
Command addCompareCommand(CLI::App& parent) { return makeCompare(parent); }
Command addVersionCommand(CLI::App& parent) { return makeVersion(parent); }

}  // namespace idvr::cli
