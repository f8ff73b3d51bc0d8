// The layout options of a headerless (.raw) volume file, shared by the commands that read one:
// `--raw-dims X Y Z` and its companions, or with a prefix for a second input (`--like-raw-dims`).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "idvr/volume.hpp"

namespace idvr::cli {

struct RawLayoutOptions {
  explicit RawLayoutOptions(std::string optionPrefix = "") : prefix(std::move(optionPrefix)) {}

  std::string prefix;  // "" or "like-": the options are --PREFIXraw-dims, ...
  std::vector<int> dims;
  std::string type;
  std::vector<double> spacing;
  bool bigEndian = false;
  // Signed, so that a negative count is refused rather than wrapped to 2^64 - N.
  std::optional<std::int64_t> headerBytes;

  bool given() const {
    return !dims.empty() || !type.empty() || !spacing.empty() || bigEndian ||
           headerBytes.has_value();
  }
  std::string option(const char* name) const {
    std::string text = "--";  // appended: GCC 12 warns falsely (-Wrestrict) on "--" + prefix
    text += prefix;
    text += "raw-";
    return text += name;
  }
};

// Adds the five options to `app`, for the file that `whose` names ("VOLUME", "the --like file").
void addRawLayoutOptions(CLI::App* app, RawLayoutOptions& options, const std::string& whose);

// The layout the options state for `file`, or none when none is given. Any of them without
// --raw-dims, a dimension outside 1 .. maxDimension, an unknown type, a spacing that is not
// positive and finite, and a negative header are InputErrors naming the file and the option.
std::optional<RawLayout> rawLayoutFrom(const RawLayoutOptions& options, const std::string& file,
                                       int maxDimension);

}  // namespace idvr::cli
