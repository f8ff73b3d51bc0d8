// The header of a MetaImage file (.mhd, .mha) checked by idvr itself before ITK reads it, and its
// payload checked against it. MetaIO, inside ITK 5.2, reports any field it cannot parse (a "nan",
// too few values for NDims) as "File cannot be read: ... No such file or directory", the same as
// a missing data file, and prints its own reasons on the console; and it leaves the voxels that a
// short data file, an empty LOCAL payload or a "compressed" payload that is not does not hold as
// zeros, without an error. Field names are matched as MetaIO matches them: exactly, case and all.
// Kept out of volume_io_itk.cpp because it needs no ITK header (and so gets the fuzz build's
// instrumentation).
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "idvr/error.hpp"
#include "volume_io_detail.hpp"

namespace fs = std::filesystem;

namespace idvr::detail {

namespace {

std::string trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return "";
  const auto last = s.find_last_not_of(" \t\r\n");
  return s.substr(first, last - first + 1);
}

std::vector<std::string> words(const std::string& s) {
  std::vector<std::string> out;
  std::string word;
  for (char c : s + " ") {
    if (c == ' ' || c == '\t' || c == '\r' || c == '\n') {
      if (!word.empty()) out.push_back(word);
      word.clear();
    } else {
      word += c;
    }
  }
  return out;
}

std::optional<long long> wholeNumber(const std::string& text) {
  if (text.empty()) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (errno != 0 || *end != '\0') return std::nullopt;
  return v;
}

// Bytes per value of a MetaIO element type; 0 for a name MetaIO does not know.
std::uint64_t elementBytes(const std::string& type) {
  static const std::map<std::string, std::uint64_t> sizes{
      {"MET_CHAR", 1},      {"MET_UCHAR", 1},      {"MET_SHORT", 2}, {"MET_USHORT", 2},
      {"MET_INT", 4},       {"MET_UINT", 4},       {"MET_LONG", 4},  {"MET_ULONG", 4},
      {"MET_LONG_LONG", 8}, {"MET_ULONG_LONG", 8}, {"MET_FLOAT", 4}, {"MET_DOUBLE", 8}};
  std::string base = type;
  const std::string array = "_ARRAY";
  if (base.size() > array.size() &&
      base.compare(base.size() - array.size(), array.size(), array) == 0)
    base.resize(base.size() - array.size());
  const auto found = sizes.find(base);
  return found == sizes.end() ? 0 : found->second;
}

struct MetaHeader {
  std::map<std::string, std::string> fields;  // as written, the first of each
  std::uint64_t end = 0;                      // byte offset just past the ElementDataFile line
  std::vector<std::string> listed;            // file names after "ElementDataFile = LIST"
};

// The "Key = Value" lines up to and including ElementDataFile, which ends MetaIO's header, from
// the first MiB of the file (a header is a few hundred bytes; this bounds what a binary file
// without line ends costs).
std::optional<MetaHeader> readHeader(const fs::path& header) {
  std::ifstream file(header, std::ios::binary);
  if (!file) throw InputError(header.string(), "", "cannot be opened");
  std::string start(std::size_t(1) << 20, '\0');
  file.read(start.data(), std::streamsize(start.size()));
  start.resize(std::size_t(file.gcount()));
  std::istringstream in(start);
  MetaHeader h;
  std::string line;
  while (std::getline(in, line)) {
    const std::size_t equals = line.find('=');
    if (equals == std::string::npos) continue;
    const std::string key = trim(line.substr(0, equals));
    const std::string value = trim(line.substr(equals + 1));
    h.fields.emplace(key, value);
    if (key == "ElementDataFile") {
      const auto at = in.tellg();
      h.end = at >= 0 ? std::uint64_t(at) : start.size();
      const std::vector<std::string> dataWords = words(value);
      if (!dataWords.empty() && dataWords[0] == "LIST") {
        while (std::getline(in, line)) {
          const std::string name = trim(line);
          if (!name.empty()) h.listed.push_back(name);
        }
      }
      return h;
    }
  }
  return std::nullopt;
}

std::string plural(std::uint64_t n, const char* word) {
  return std::to_string(n) + " " + word + (n == 1 ? "" : "s");
}

}  // namespace

void checkMetaImage(const fs::path& headerPath, int maxDimension) {
  const std::string file = headerPath.string();
  const auto parsed = readHeader(headerPath);
  if (!parsed) {
    throw InputError(file, "ElementDataFile",
                     "the header has no ElementDataFile line (which names where the voxels are "
                     "and ends the header)");
  }
  const MetaHeader& h = *parsed;
  auto field = [&](const char* name) -> const std::string* {
    const auto found = h.fields.find(name);
    return found == h.fields.end() ? nullptr : &found->second;
  };

  const std::string* ndimsText = field("NDims");
  if (ndimsText == nullptr) throw InputError(file, "NDims", "the header has no NDims line");
  const auto ndims = wholeNumber(*ndimsText);
  if (!ndims || *ndims < 1 || *ndims > 10) {
    throw InputError(file, "NDims", "'" + *ndimsText + "' is not a number of dimensions (1 to 10)");
  }
  const std::size_t n = std::size_t(*ndims);

  // The first `count` values of a numeric field; MetaIO ignores any beyond them.
  auto numbers = [&](const char* name, std::size_t count) -> std::optional<std::vector<double>> {
    const std::string* text = field(name);
    if (text == nullptr) return std::nullopt;
    const std::vector<std::string> values = words(*text);
    if (values.size() < count) {
      throw InputError(file, name,
                       "NDims is " + std::to_string(n) + ", so " + name + " needs " +
                           std::to_string(count) + " values; it has " +
                           std::to_string(values.size()));
    }
    std::vector<double> out;
    for (std::size_t k = 0; k < count; ++k) {
      char* end = nullptr;
      const double v = std::strtod(values[k].c_str(), &end);
      if (end == values[k].c_str() || *end != '\0') {
        throw InputError(file, name,
                         "value " + std::to_string(k + 1) + " '" + values[k].substr(0, 32) +
                             "' is not a number");
      }
      if (!std::isfinite(v)) {
        throw InputError(file, name,
                         "value " + std::to_string(k + 1) + " is " + values[k].substr(0, 32) +
                             "; it must be finite");
      }
      out.push_back(v);
    }
    return out;
  };

  const std::string* dimText = field("DimSize");
  if (dimText == nullptr) throw InputError(file, "DimSize", "the header has no DimSize line");
  const std::vector<std::string> dimWords = words(*dimText);
  if (dimWords.size() < n) {
    throw InputError(file, "DimSize",
                     "NDims is " + std::to_string(n) + ", so DimSize needs " + std::to_string(n) +
                         " values; it has " + std::to_string(dimWords.size()));
  }
  std::uint64_t voxels = 1;
  bool sizeKnown = maxDimension > 0;
  std::string sizeText;
  for (std::size_t axis = 0; axis < n; ++axis) {
    const auto d = wholeNumber(dimWords[axis]);
    if (!d || *d < 1) {
      throw InputError(file, "DimSize",
                       "axis " + std::to_string(axis) + " has '" + dimWords[axis].substr(0, 32) +
                           "' voxels; every axis needs a whole number of at least 1");
    }
    // Past the limit checkClaim names it, with every axis, once ITK has read the header; the
    // payload is then not checked here (nor multiplied out).
    if (*d > maxDimension) sizeKnown = false;
    if (sizeKnown) voxels *= std::uint64_t(*d);  // at most 10 axes of at most 2^31: see below
    if (sizeKnown && voxels > (std::uint64_t(1) << 62) / std::uint64_t(maxDimension)) {
      sizeKnown = false;
    }
    sizeText += (axis > 0 ? " x " : "") + dimWords[axis];
  }

  for (const char* name : {"ElementSpacing", "ElementSize"}) {
    if (const auto values = numbers(name, n)) {
      for (std::size_t axis = 0; axis < n; ++axis) {
        if (!((*values)[axis] > 0.0)) {
          throw InputError(file, name,
                           "the spacing of axis " + std::to_string(axis) + " is " +
                               words(*field(name))[axis] + "; it must be positive and finite");
        }
      }
    }
  }
  for (const char* name : {"Offset", "Position", "Origin", "CenterOfRotation"}) numbers(name, n);
  for (const char* name : {"TransformMatrix", "Rotation", "Orientation"}) numbers(name, n * n);

  std::uint64_t channels = 1;
  if (const std::string* text = field("ElementNumberOfChannels")) {
    const auto c = wholeNumber(trim(*text));
    if (!c || *c < 1 || *c > 1000000) {
      throw InputError(file, "ElementNumberOfChannels",
                       "'" + text->substr(0, 32) + "' is not a number of channels (at least 1)");
    }
    channels = std::uint64_t(*c);
  }
  const std::string* typeText = field("ElementType");
  if (typeText == nullptr) {
    throw InputError(file, "ElementType", "the header has no ElementType line");
  }
  const std::uint64_t valueBytes = elementBytes(*typeText);
  if (valueBytes == 0) {
    throw InputError(file, "ElementType",
                     "unknown element type '" + typeText->substr(0, 32) +
                         "'; MetaImage's are MET_UCHAR, MET_CHAR, MET_SHORT, MET_USHORT, "
                         "MET_INT, MET_UINT, MET_FLOAT, MET_DOUBLE, ...");
  }
  long long headerSize = 0;
  if (const std::string* text = field("HeaderSize")) {
    const auto v = wholeNumber(trim(*text));
    if (!v || *v < -1) {
      throw InputError(file, "HeaderSize",
                       "'" + text->substr(0, 32) +
                           "' is not a byte count (-1 puts the voxels at the end of the file)");
    }
    headerSize = *v;
  }
  auto isTrue = [&](const char* name, bool otherwise) {
    const std::string* text = field(name);
    if (text == nullptr || text->empty()) return otherwise;
    return (*text)[0] == 'T' || (*text)[0] == 't' || (*text)[0] == '1';
  };
  const bool compressed = isTrue("CompressedData", false);
  const bool binary = isTrue("BinaryData", true);

  // Where the voxels are: the header file itself past its last line (LOCAL), a list of files
  // (LIST, one slice or block each), a printf pattern with <min> <max> <step>, or one file.
  const std::string dataValue = *field("ElementDataFile");
  const std::vector<std::string> dataWords = words(dataValue);
  if (dataWords.empty()) {
    throw InputError(file, "ElementDataFile", "names no data file (LOCAL, LIST or a file name)");
  }
  std::vector<std::string> names;
  bool local = false;
  if (dataWords[0] == "LOCAL") {
    local = true;
  } else if (dataWords[0] == "LIST") {
    names = h.listed;
    if (names.empty()) {
      throw InputError(file, "ElementDataFile", "LIST is followed by no file names");
    }
  } else if (dataWords[0].find('%') != std::string::npos && dataWords.size() >= 5) {
    // MetaIO's fifth value, the dimension of each file, makes ITK 5.2 read every voxel as zero.
    throw InputError(file, "ElementDataFile",
                     "the file name pattern '" + dataWords[0].substr(0, 64) +
                         "' has a fifth value (" + dataWords[4].substr(0, 32) +
                         ", the dimension of each file), which ITK 5.2 reads as all zeros; not "
                         "supported: give only <min> <max> <step>, one slice per file");
  } else if (dataWords[0].find('%') != std::string::npos && dataWords.size() >= 4) {
    const auto min = wholeNumber(dataWords[1]), max = wholeNumber(dataWords[2]),
               step = wholeNumber(dataWords[3]);
    constexpr long long kBound = 1000000000;  // keeps max - min far from overflowing
    if (!min || !max || !step || *step == 0 || std::llabs(*min) > kBound ||
        std::llabs(*max) > kBound || (*max - *min) / *step < 0 || (*max - *min) / *step > 100000) {
      throw InputError(file, "ElementDataFile",
                       "the file name pattern's <min> <max> <step> (" + dataWords[1] + " " +
                           dataWords[2] + " " + dataWords[3] + ") do not count from min to max");
    }
    // Leave formats other than one %d (with flags and width) to MetaIO: it uses sprintf.
    const std::string& format = dataWords[0];
    const std::size_t percent = format.find('%');
    std::size_t conversion = format.find_first_not_of("0123456789-+ ", percent + 1);
    if (conversion == std::string::npos || format[conversion] != 'd' ||
        format.find('%', conversion) != std::string::npos) {
      return;
    }
    for (long long index = *min; *step > 0 ? index <= *max : index >= *max; index += *step) {
      char name[4096];
      std::snprintf(name, sizeof name, format.c_str(), int(index));
      names.push_back(name);
    }
  } else {
    names.push_back(dataValue);  // MetaIO takes the whole value, blanks included
  }

  const fs::path folder = headerPath.parent_path();
  std::vector<fs::path> files;
  std::error_code ec;
  for (const std::string& name : names) {
    const fs::path dataFile = fs::path(name).is_absolute() ? fs::path(name) : folder / name;
    if (!fs::exists(dataFile, ec)) {
      throw InputError(file, "ElementDataFile",
                       "'" + name + "' does not exist (looked for " + dataFile.string() + ")");
    }
    if (!fs::is_regular_file(dataFile, ec)) {
      throw InputError(file, "ElementDataFile", "'" + name + "' is not a regular file");
    }
    files.push_back(dataFile);
  }
  if (!sizeKnown) return;

  const std::uint64_t values = voxels * channels;
  if (local) files = {headerPath};
  if (!binary) {
    // Text values, read as MetaIO reads them: a number (operator>> into a double), then one
    // separator character skipped. MetaIO leaves the voxels after a value it cannot read as
    // zeros and reports nothing to ITK.
    if (compressed) {
      throw InputError(file, "CompressedData",
                       "CompressedData = True with BinaryData = False (compressed text values) "
                       "is not supported");
    }
    if (headerSize == -1) {
      throw InputError(file, "HeaderSize",
                       "HeaderSize = -1 (the voxels at the end of the file) cannot be used with "
                       "text values (BinaryData = False)");
    }
    if (values % files.size() != 0) return;
    const std::uint64_t share = values / files.size();
    for (std::size_t k = 0; k < files.size(); ++k) {
      const std::string quoted =
          local ? std::string("the LOCAL payload") : "data file '" + names[k] + "'";
      std::ifstream in(files[k], std::ios::binary);
      if (!in) throw InputError(file, "ElementDataFile", quoted + " cannot be opened");
      std::uint64_t start = local ? h.end : 0;
      if (headerSize > 0) start += std::uint64_t(headerSize);
      in.seekg(std::streamoff(start));
      for (std::uint64_t got = 0; got < share; ++got) {
        double value = 0.0;
        const auto at = in.tellg();
        in >> value;
        if (!in) {
          in.clear();
          in.seekg(at);
          std::string token;
          in >> token;
          const std::string where = quoted + " (text values, BinaryData = False) ";
          if (token.empty()) {
            throw InputError(
                file, "size",
                where + "holds " + plural(got, "value") + " but the header needs " +
                    std::to_string(share) +
                    (files.size() > 1
                         ? " (its share of " + std::to_string(values) + ", " + sizeText + " voxels)"
                         : " (" + sizeText + " voxels" +
                               (channels > 1 ? " of " + plural(channels, "channel") : "") + ")"));
          }
          throw InputError(file, "ElementDataFile",
                           where + "value " + std::to_string(got + 1) + " '" + token.substr(0, 32) +
                               "' is not a number");
        }
        in.get();
      }
    }
    return;
  }
  if (values > (std::uint64_t(1) << 62) / valueBytes) return;  // over any budget
  const std::uint64_t payloadBytes = values * valueBytes;
  const std::string needs = std::to_string(payloadBytes) + " bytes (" + sizeText + " voxels of " +
                            plural(channels * valueBytes, "byte") + ")";

  if (files.size() > 1 && (compressed || payloadBytes % files.size() != 0)) return;
  const std::uint64_t share = payloadBytes / files.size();
  for (std::size_t k = 0; k < files.size(); ++k) {
    const std::string quoted =
        local ? std::string("the LOCAL payload") : "data file '" + names[k] + "'";
    const std::uint64_t fileSize = fs::file_size(files[k], ec);
    if (ec) throw InputError(file, "ElementDataFile", quoted + ": cannot read its size");
    std::uint64_t start = local ? h.end : 0;
    if (headerSize > 0) start += std::uint64_t(headerSize);
    if (!compressed) {
      const std::uint64_t available = fileSize > start ? fileSize - start : 0;
      if (available < share) {
        std::string detail = std::to_string(share) + " bytes";
        if (files.size() > 1) {
          detail += " (its share of " + needs + ")";
        } else {
          detail = needs;
        }
        if (start > 0) detail += " after " + plural(start, "byte") + " of header";
        throw InputError(file, "size",
                         quoted + " is too short: the header needs " + detail + ", the file has " +
                             plural(fileSize, "byte"));
      }
      continue;
    }
    std::ifstream in(files[k], std::ios::binary);
    if (headerSize == -1) start = local ? h.end : 0;  // MetaIO reads a compressed payload whole
    in.seekg(std::streamoff(start));
    std::string cause;
    const std::uint64_t got = inflatedLength(in, share, Compressed::OneZlibOrGzipStream, cause);
    if (!cause.empty()) {
      throw InputError(file, "CompressedData",
                       quoted +
                           " is not the zlib-compressed data that CompressedData = True "
                           "says (" +
                           cause + " after " + plural(got, "byte") + " of output)");
    }
    if (got < share) {
      throw InputError(file, "size",
                       quoted + " (compressed) is too short: the header needs " + needs +
                           " once inflated, it holds " + plural(got, "byte"));
    }
  }
}

}  // namespace idvr::detail
