// Pieces shared by the subcommands: argument checks that run before any work, output naming,
// and the SIGINT/SIGTERM policy (never leave a partial output behind).
#pragma once

#include <filesystem>
#include <string>
#include <utility>

#include <CLI/CLI.hpp>

#include "idvr/error.hpp"

namespace idvr::cli {

// Thrown between frames (or after a write finished) once SIGINT/SIGTERM arrived; main() turns it
// into exit code 128 + signal.
struct Interrupted {
  int exitCode;
};

// While nothing is being written, a signal ends the process at once (there is nothing to clean
// up: outputs are only ever created by a write). Inside a WritingSection the signal is deferred
// until the write has renamed its file into place, so no temporary file is left behind.
void installSignalHandlers();

class WritingSection {
 public:
  WritingSection();
  ~WritingSection();
  WritingSection(const WritingSection&) = delete;
  WritingSection& operator=(const WritingSection&) = delete;
};

// Throws Interrupted when a signal has arrived.
void throwIfInterrupted();

// InputError naming `option` unless `path` ends in .png, .exr, .tif or .tiff (any case).
void requireImageExtension(const std::filesystem::path& path, const std::string& option);
// InputError naming `option` unless `path` ends in a volume format the writers know (.nii,
// .nii.gz, .mha, .mhd lowercase only; .nrrd, .nhdr, .raw any case).
void requireVolumeExtension(const std::filesystem::path& path, const std::string& option);
// True when `path` ends in .raw (any case): a headerless volume file.
bool isRawPath(const std::filesystem::path& path);
// InputError naming `option` unless `path` ends in .exr.
void requireExrExtension(const std::filesystem::path& path, const std::string& option);
// InputError naming `option` unless the folder `path` goes into exists and a file can be created
// in it (tried: a hidden probe file is created and removed at once), and `path` is not a folder,
// so that a long render does not end in a failed write.
void requireWritableFolder(const std::filesystem::path& path, const std::string& option);
// InputError naming `option` when `path` is an existing folder (the output name is taken).
void requireNotFolder(const std::filesystem::path& path, const std::string& option);

// What a written output replaces: the canonical folder and the file name. Outputs are renamed
// into place, so a name that is a symbolic link is replaced itself; two outputs collide exactly
// when their folders are the same folder and their names are equal.
std::string outputIdentity(const std::filesystem::path& path);
// The canonical form of the folder `path` goes into (links resolved, as far as it exists).
std::filesystem::path canonicalFolder(const std::filesystem::path& path);
// True when writing `output` would replace or write through the existing file `input`: the
// same identity, or (for links) the same file.
bool wouldOverwrite(const std::filesystem::path& output, const std::filesystem::path& input);

// For option values: integers are decimal (CLI11 alone reads a leading 0 as octal and 0x as
// hex); leading zeros are dropped ("010" is 10) and anything but [+-]digits is refused, with
// the option named.
CLI::Validator decimalInteger();
// The same for floating-point options: [+-]digits[.digits][e[+-]digits] only, so no hex floats
// (CLI11 reads "0x10" as 16), no "inf", "nan" or "infinity" spellings, and no value that
// overflows a double; the option is named.
CLI::Validator decimalNumber();
// Refuses an empty value ("" given for a file name would otherwise read as "not given").
CLI::Validator nonEmpty();

// InputError naming `option` unless `value` is finite.
void requireFinite(double value, const std::string& option);

// Splits "dir/brain.nii.gz" into ("dir/brain", ".nii.gz"): the compound volume extensions stay
// whole so that derived names keep a readable extension.
std::pair<std::string, std::string> splitExtension(const std::filesystem::path& path);

// "out.png", 7 -> "out_0007.png" (the turntable and time-sequence naming).
std::filesystem::path framePath(const std::filesystem::path& path, int frame, int frameCount);
// "s.nii.gz", "labels" -> "s_labels.nii.gz".
std::filesystem::path suffixedPath(const std::filesystem::path& path, const std::string& suffix);

}  // namespace idvr::cli
