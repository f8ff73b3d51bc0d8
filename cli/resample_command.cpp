// `idvr resample`: a volume onto another volume's grid, so that a segmentation made on another
// grid can join a scene (every volume of a scene lies on one grid; scene validation names the
// grids' difference and suggests this command).
#include <algorithm>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "commands.hpp"
#include "idvr/error.hpp"
#include "idvr/volume_io.hpp"
#include "idvr/volume_resample.hpp"
#include "output_files.hpp"
#include "raw_layout_options.hpp"

namespace idvr::cli {

namespace {

struct ResampleOptions {
  std::string source;
  std::string like;
  std::string output;
  std::string interpolation = "nearest";
  double fill = 0.0;
  std::string nonFinite = "reject";
  std::optional<double> replaceWith;
  RawLayoutOptions raw;               // VOLUME as a headerless file
  RawLayoutOptions likeRaw{"like-"};  // GRID_VOLUME as a headerless file
};

// The integer values that occur in a volume of at most 65536 distinct ones (8- and 16-bit
// types), as a presence table indexed by value + 32768.
std::vector<bool> valuesPresent(const Volume& volume) {
  std::vector<bool> present(65536, false);
  const std::size_t count = volume.grid().voxelCount();
  for (std::size_t i = 0; i < count; ++i)
    present[std::size_t(int(volume.valueAt(i)) + 32768)] = true;
  return present;
}

// Labels that resampling dropped: present in the source, in no voxel of the result (cropped
// away, or thinner than the target's voxels under nearest sampling). Only for integer volumes.
std::string lostValues(const Volume& source, const Volume& result) {
  if (source.type() == VoxelType::Float32) return "";
  const std::vector<bool> before = valuesPresent(source), after = valuesPresent(result);
  std::string lost;
  int listed = 0, total = 0;
  for (std::size_t v = 0; v < before.size(); ++v) {
    if (!before[v] || after[v]) continue;
    ++total;
    if (listed < 20) {
      lost += (lost.empty() ? "" : ", ") + std::to_string(int(v) - 32768);
      ++listed;
    }
  }
  if (total > listed) lost += " and " + std::to_string(total - listed) + " more";
  return lost;
}

// An integer volume of at most this many distinct values is taken for a label volume (a CT or
// MR field holds thousands; atlases such as AAL hold about a hundred labels).
constexpr long kMostLabels = 128;

// Under linear interpolation of an integer volume that looks like labels: how many voxels of the
// result hold another value than nearest sampling gives them, the blends of neighbouring labels
// (a blend of labels 0 and 3 is 1 or 2, another label); empty when the volume does not look
// like labels or no voxel differs (the same grid, say).
std::string blendedLabels(const Volume& source, const Grid& target, const Volume& linear,
                          float fill) {
  if (source.type() == VoxelType::Float32) return "";
  const std::vector<bool> present = valuesPresent(source);
  const long distinct = long(std::count(present.begin(), present.end(), true));
  if (distinct > kMostLabels) return "";
  const Volume nearest = resampleOnto(source, target, Interpolation::Nearest, fill).volume;
  std::size_t differing = 0;
  for (std::size_t i = 0; i < target.voxelCount(); ++i)
    differing += nearest.valueAt(i) != linear.valueAt(i) ? 1 : 0;
  if (differing == 0) return "";
  return "the source holds only " + std::to_string(distinct) +
         " distinct values, like a label volume, and " + std::to_string(differing) + " of " +
         std::to_string(target.voxelCount()) +
         " voxels of the result hold another value than nearest sampling gives them";
}

// A raw file keeps the dimensions and the spacing only: read back, it lies at the origin with
// axis-aligned voxels.
bool rawKeepsPlacement(const Grid& g) {
  Grid raw;
  raw.dims = g.dims;
  raw.spacing = g.spacing;
  raw.indexToWorld = glm::dmat4(1.0);
  for (int a = 0; a < 3; ++a) raw.indexToWorld[a][a] = g.spacing[a];
  return g.sameAs(raw);
}

VolumeReadOptions sourceReadOptions(const ResampleOptions& o) {
  VolumeReadOptions read;
  if (o.nonFinite == "replace") {
    read.nonFinite = NonFinitePolicy::Replace;
  } else if (o.nonFinite != "reject") {
    throw InputError("", "--non-finite",
                     "unknown policy '" + o.nonFinite + "' (valid: reject, replace)");
  }
  if (o.replaceWith) {
    if (read.nonFinite != NonFinitePolicy::Replace)
      throw InputError("", "--replace-with", "needs --non-finite replace");
    requireFinite(*o.replaceWith, "--replace-with");
    read.replaceWith = float(*o.replaceWith);
  }
  return read;
}

int runResample(const ResampleOptions& o) {
  Interpolation interpolation;
  if (o.interpolation == "nearest") {
    interpolation = Interpolation::Nearest;
  } else if (o.interpolation == "linear") {
    interpolation = Interpolation::Linear;
  } else {
    throw InputError("", "--interpolation",
                     "unknown interpolation '" + o.interpolation +
                         "' (valid: nearest for labels, linear for fields)");
  }
  requireFinite(o.fill, "--fill");
  VolumeReadOptions sourceRead = sourceReadOptions(o);
  sourceRead.raw = rawLayoutFrom(o.raw, o.source, sourceRead.maxDimension);
  // Only the grid of --like is read from it, so its voxels may be anything.
  VolumeReadOptions likeRead;
  likeRead.nonFinite = NonFinitePolicy::Replace;
  likeRead.raw = rawLayoutFrom(o.likeRaw, o.like, likeRead.maxDimension);
  requireVolumeExtension(o.output, "--output");
  requireWritableFolder(o.output, "--output");
  for (const std::string& input : {o.source, o.like})
    if (wouldOverwrite(o.output, input))
      throw InputError(o.output, "--output",
                       "names the input volume '" + input + "'; write the result to another file");

  Volume source;
  try {
    source = readVolume(o.source, sourceRead);
  } catch (const NonFiniteVoxelsError& e) {
    throw InputError(e.file(), "voxels",
                     e.describe() +
                         "; to substitute them, give --non-finite replace (NaN becomes "
                         "--replace-with, default 0; +Inf and -Inf the largest and smallest "
                         "finite voxel)");
  }
  if (o.nonFinite == "replace" && source.type() != VoxelType::Float32)
    std::fprintf(stderr,
                 "idvr: warning: %s: --non-finite: the volume holds %s voxels, which are never "
                 "NaN or infinite; the option does nothing here\n",
                 o.source.c_str(), voxelTypeName(source.type()));
  const Volume like = readVolume(o.like, likeRead);
  ResampleResult result;
  try {
    result = resampleOnto(source, like.grid(), interpolation, float(o.fill));
  } catch (const InputError& e) {
    throw InputError(o.source, e.field() == "fill" ? "--fill" : e.field(), e.message());
  }
  throwIfInterrupted();
  {
    WritingSection writing;
    StagedOutputs outputs;
    outputs.addVolume(o.output, "--output", result.volume);
    outputs.commit();
  }
  const Grid& g = like.grid();
  std::string readBack;  // a raw output has no header: what reading it back takes
  if (isRawPath(o.output)) {
    RawLayout layout;
    layout.dims = g.dims;
    layout.type = source.type();
    layout.spacing = g.spacing;
    readBack = "; raw, no header: read it with " + rawLayoutArguments(layout);
  }
  std::printf("%s (%s, %dx%dx%d, the grid of %s%s)\n", o.output.c_str(),
              voxelTypeName(source.type()), g.dims[0], g.dims[1], g.dims[2], o.like.c_str(),
              readBack.c_str());
  if (!readBack.empty() && !rawKeepsPlacement(g))
    std::fprintf(stderr,
                 "idvr: warning: %s: a raw file keeps no origin or direction: read back, it lies "
                 "at the origin with axis-aligned voxels, not on the grid of %s; write .nii.gz, "
                 ".nrrd or .mha to keep that grid\n",
                 o.output.c_str(), o.like.c_str());
  if (result.outsideCount > 0) {
    std::fprintf(stderr,
                 "idvr: note: %zu of %zu voxels lie outside %s and were set to %g (--fill)\n",
                 result.outsideCount, g.voxelCount(), o.source.c_str(), o.fill);
  }
  if (interpolation == Interpolation::Nearest) {
    const std::string lost = lostValues(source, result.volume);
    if (!lost.empty())
      std::fprintf(stderr, "idvr: warning: %s: values in no voxel of the result: %s\n",
                   o.source.c_str(), lost.c_str());
  } else {
    const std::string blended = blendedLabels(source, like.grid(), result.volume, float(o.fill));
    if (!blended.empty())
      std::fprintf(stderr,
                   "idvr: warning: %s: --interpolation linear: %s, blends of neighbouring "
                   "labels; for labels use --interpolation nearest\n",
                   o.source.c_str(), blended.c_str());
  }
  throwIfInterrupted();
  return kExitOk;
}

}  // namespace

Command addResampleCommand(CLI::App& parent) {
  auto options = std::make_shared<ResampleOptions>();
  ResampleOptions& o = *options;
  CLI::App* app =
      parent.add_subcommand("resample", "Resample a volume onto the grid of another volume");
  app->footer(
      "Every volume of a scene lies on one voxel grid. A segmentation on another grid (cropped, "
      "at another resolution or orientation) is resampled onto its image's grid by world "
      "position (origin, spacing and direction as the files state them): nearest for label "
      "volumes (labels stay labels), linear for fields. Voxels outside the source get --fill. "
      "The result keeps the source's voxel type.");
  app->add_option("volume", o.source, "Volume to resample")->required()->check(nonEmpty());
  app->add_option("--like", o.like, "Volume whose grid the result takes")
      ->required()
      ->check(nonEmpty());
  app->add_option("-o,--output", o.output, "Output volume: .nii, .nii.gz, .nrrd, .nhdr, .mha, ...")
      ->required()
      ->check(nonEmpty());
  app->add_option("--interpolation", o.interpolation, "nearest (labels) or linear (fields)")
      ->capture_default_str();
  app->add_option("--fill", o.fill, "Value of voxels outside the source (default 0)")
      ->transform(decimalNumber());
  app->add_option("--non-finite", o.nonFinite,
                  "NaN and Inf voxels of a float source: reject (an error) or replace")
      ->capture_default_str();
  app->add_option("--replace-with", o.replaceWith,
                  "With --non-finite replace: the value NaN voxels get (default 0; Inf voxels "
                  "get the largest or smallest finite one)")
      ->transform(decimalNumber());
  addRawLayoutOptions(app, o.raw, "VOLUME");
  addRawLayoutOptions(app, o.likeRaw, "the --like volume");
  return {app, [options] { return runResample(*options); }};
}

}  // namespace idvr::cli
