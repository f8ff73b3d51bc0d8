// The data files of a detached NRRD header (and an attached gzip payload), checked before the
// voxels are read, so that a missing, short or mistyped payload gets a message naming the
// header's field. (The voxels are
// then read by readNrrdVoxels, which also cleans up after any failure this does not foresee:
// ITK 5.2's NrrdImageIO::Read leaks its Nrrd and teem's error text on every such failure.) Only
// the fields that locate and bound the payload are parsed; ITK has already accepted the header,
// so anything this parser does not understand is left to teem rather than rejected. Kept out of
// volume_io_itk.cpp because it needs no ITK header (and so gets the fuzz build's
// instrumentation and coverage).
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "idvr/error.hpp"
#include "volume_io_detail.hpp"

namespace fs = std::filesystem;

namespace idvr::detail {

namespace {

enum class Encoding { Raw, Text, Hex, Gzip, Bzip2, Unknown };

struct DataLayout {
  std::vector<std::string> dataFiles;  // as written in the header
  Encoding encoding = Encoding::Raw;
  long long byteSkip = 0;  // -1: the payload is the last bytes of the file
  long long lineSkip = 0;
  bool understood = true;  // false: a form this parser does not know; ITK decides
  // With no data file: the byte offset of an attached payload (just past the blank line that
  // ends the header), or empty when the header runs to the end of the file.
  std::optional<std::uint64_t> attachedAt;
  std::vector<std::string> spacings;  // the words of the "spacings" field, if any
};

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower((unsigned char)c));
  return s;
}

std::string trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return "";
  const auto last = s.find_last_not_of(" \t\r\n");
  return s.substr(first, last - first + 1);
}

std::optional<long long> parseInteger(const std::string& text) {
  const std::string t = trim(text);
  if (t.empty()) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const long long value = std::strtoll(t.c_str(), &end, 10);
  if (errno != 0 || *end != '\0') return std::nullopt;
  return value;
}

Encoding encodingNamed(const std::string& name) {
  const std::string n = lower(trim(name));
  if (n == "raw") return Encoding::Raw;
  if (n == "txt" || n == "text" || n == "ascii") return Encoding::Text;
  if (n == "hex") return Encoding::Hex;
  if (n == "gz" || n == "gzip") return Encoding::Gzip;
  if (n == "bz2" || n == "bzip2") return Encoding::Bzip2;
  return Encoding::Unknown;
}

const char* encodingName(Encoding e) {
  switch (e) {
    case Encoding::Raw: return "raw";
    case Encoding::Text: return "text";
    case Encoding::Hex: return "hex";
    case Encoding::Gzip: return "gzip";
    case Encoding::Bzip2: return "bzip2";
    case Encoding::Unknown: break;
  }
  return "unknown";
}

// Whether teem reads a "data file" value as "<format> <min> <max> <step> [<subdim>]": its first
// conversion (past any "%%") is %d, possibly with a width.
bool isFilePattern(const std::string& value) {
  std::size_t at = 0;
  while (true) {
    at = value.find('%', at);
    if (at == std::string::npos || at + 1 >= value.size()) return false;
    if (value[at + 1] != '%') break;
    at += 2;
  }
  std::size_t next = at + 1;
  while (next < value.size() && std::isdigit((unsigned char)value[next])) ++next;
  return next < value.size() && value[next] == 'd';
}

// The file names of a pattern value. teem hands the format to sprintf with one int, so a format
// with any other conversion is refused here rather than left to undefined behaviour.
std::vector<std::string> expandFilePattern(const fs::path& header, const std::string& value) {
  std::vector<std::string> words;
  std::string word;
  for (char c : value + " ") {
    if (c == ' ' || c == '\t') {
      if (!word.empty()) words.push_back(word);
      word.clear();
    } else {
      word += c;
    }
  }
  const std::string file = header.string();
  if (words.size() < 4) {
    throw InputError(file, "data file",
                     "a file name pattern needs <min> <max> <step> after '" + words[0] + "'");
  }
  const std::string& format = words[0];
  std::string prefix, suffix;
  bool zeroPad = false, found = false;
  std::size_t width = 0;
  for (std::size_t i = 0; i < format.size(); ++i) {
    if (format[i] != '%') {
      (found ? suffix : prefix) += format[i];
      continue;
    }
    if (i + 1 < format.size() && format[i + 1] == '%') {
      (found ? suffix : prefix) += '%';
      ++i;
      continue;
    }
    std::size_t j = i + 1;
    if (!found && j < format.size() && format[j] == '0') zeroPad = true;
    while (j < format.size() && std::isdigit((unsigned char)format[j])) {
      if (!found) width = std::min<std::size_t>(width * 10 + std::size_t(format[j] - '0'), 1000);
      ++j;
    }
    if (found || j >= format.size() || format[j] != 'd' || width > 64) {
      throw InputError(file, "data file",
                       "the file name pattern '" + format +
                           "' must hold exactly one %d conversion (with a width of at most 64) "
                           "and no other");
    }
    found = true;
    i = j;
  }
  const auto min = parseInteger(words[1]), max = parseInteger(words[2]),
             step = parseInteger(words[3]);
  constexpr long long kBound = 1000000000;  // keeps the arithmetic below far from overflow
  constexpr long long kMaxFiles = 100000;
  if (!min || !max || !step || *step == 0 || std::llabs(*min) > kBound ||
      std::llabs(*max) > kBound || std::llabs(*step) > kBound ||
      (*max - *min) * (*step > 0 ? 1 : -1) < 0) {
    throw InputError(file, "data file",
                     "the file name pattern's <min> <max> <step> (" + words[1] + " " + words[2] +
                         " " + words[3] + ") do not count from min to max");
  }
  const long long count = (*step > 0 ? *max - *min : *min - *max) / std::llabs(*step) + 1;
  if (count > kMaxFiles) {
    throw InputError(file, "data file",
                     "the file name pattern names " + std::to_string(count) + " files; at most " +
                         std::to_string(kMaxFiles) + " are supported");
  }
  std::vector<std::string> names;
  for (long long n = 0, index = *min; n < count; ++n, index += *step) {
    const std::string magnitude = std::to_string(std::llabs(index));
    const std::string sign = index < 0 ? "-" : "";
    const std::size_t length = sign.size() + magnitude.size();
    const std::size_t pad = width > length ? width - length : 0;
    names.push_back(prefix +
                    (zeroPad ? sign + std::string(pad, '0') + magnitude
                             : std::string(pad, ' ') + sign + magnitude) +
                    suffix);
  }
  return names;
}

// The fields of the header that say where the payload is, read as teem reads them: field names
// in any case, stopping at the first empty line (an attached payload follows it). "data file:
// LIST" takes every later line, up to an empty one, as a file name.
DataLayout parseLayout(const fs::path& header, std::istream& in) {
  DataLayout layout;
  std::string line;
  bool first = true, listing = false;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    // teem holds each line as a C string, so it never sees what follows a NUL. A short such line
    // is not empty for teem (it counts the characters read); a long one, which teem reads in
    // pieces, can measure as empty and end the header. That case is not mimicked here: the
    // voxel read then reports it (readNrrdVoxels).
    const bool blank = line.empty();
    if (const std::size_t nul = line.find('\0'); nul != std::string::npos) line.resize(nul);
    if (first) {
      first = false;
      continue;  // the NRRD000N magic, already checked by the caller
    }
    if (listing) {
      if (blank) break;
      layout.dataFiles.push_back(line);
      continue;
    }
    if (blank) {
      if (const auto at = in.tellg(); at >= 0) layout.attachedAt = std::uint64_t(at);
      break;
    }
    if (line.empty() || line[0] == '#') continue;
    const std::size_t colon = line.find(": ");
    const std::size_t keyValue = line.find(":=");
    if (colon == std::string::npos || (keyValue != std::string::npos && keyValue < colon)) continue;
    const std::string field = lower(line.substr(0, colon));
    // teem skips the blanks after the colon but keeps trailing ones, even in a file name.
    const std::string rawValue = line.substr(colon + 2);
    const std::string value =
        rawValue.substr(std::min(rawValue.find_first_not_of(" \t"), rawValue.size()));
    if (field == "encoding") {
      layout.encoding = encodingNamed(trim(value));
      if (layout.encoding == Encoding::Unknown) layout.understood = false;
    } else if (field == "byte skip" || field == "byteskip") {
      const auto skip = parseInteger(trim(value));
      if (skip && *skip >= -1) {
        layout.byteSkip = *skip;
      } else {
        layout.understood = false;
      }
    } else if (field == "line skip" || field == "lineskip") {
      const auto skip = parseInteger(trim(value));
      if (skip && *skip >= 0) {
        layout.lineSkip = *skip;
      } else {
        layout.understood = false;
      }
    } else if (field == "spacings") {
      layout.spacings.clear();
      std::string word;
      for (char c : value + " ") {
        if (c == ' ' || c == '\t') {
          if (!word.empty()) layout.spacings.push_back(word);
          word.clear();
        } else {
          word += c;
        }
      }
    } else if (field == "data file" || field == "datafile") {
      layout.dataFiles.clear();
      if (isFilePattern(value)) {
        layout.dataFiles = expandFilePattern(header, value);
      } else if (value.rfind("LIST", 0) == 0) {
        listing = true;  // a <subdim> after LIST changes only how teem slices the payload
      } else {
        layout.dataFiles.push_back(value);
      }
    }
  }
  return layout;
}

// Byte offset just past `lines` line ends (\n, \r\n or a lone \r), or empty if the file has fewer.
std::optional<std::uint64_t> offsetAfterLines(std::istream& in, long long lines) {
  std::uint64_t offset = 0;
  long long seen = 0;
  while (seen < lines) {
    const int c = in.get();
    if (c == EOF) return std::nullopt;
    ++offset;
    if (c == '\n') {
      ++seen;
    } else if (c == '\r') {
      ++seen;
      if (in.peek() == '\n') {
        in.get();
        ++offset;
      }
    }
  }
  return offset;
}

std::string plural(std::uint64_t n, const char* word) {
  return std::to_string(n) + " " + word + (n == 1 ? "" : "s");
}

struct Payload {
  std::uint64_t elements = 0;  // values in this file
  std::uint64_t elementSize = 0;
};

// With `payload` null, only that the file exists and opens.
// `start`: where the payload's file begins (past the header, for an attached payload, whose
// `name` is then empty).
void checkOneDataFile(const fs::path& header, const std::string& name, const fs::path& dataFile,
                      const DataLayout& layout, const Payload* payload, std::uint64_t start = 0) {
  const std::string file = header.string();
  // Under the "data file" field the name alone reads best; under other fields, say what it is.
  const bool attached = name.empty();
  const std::string named = attached ? "the attached payload" : "'" + name + "'";
  const std::string quoted = attached ? named : "data file " + named;
  std::error_code ec;
  if (!fs::exists(dataFile, ec)) {
    throw InputError(file, "data file",
                     named + " does not exist (looked for " + dataFile.string() + ")");
  }
  if (!fs::is_regular_file(dataFile, ec)) {
    throw InputError(file, "data file", named + " is not a regular file");
  }
  const std::uint64_t fileSize = fs::file_size(dataFile, ec);
  if (ec) throw InputError(file, "data file", named + ": cannot read its size: " + ec.message());
  std::ifstream in(dataFile, std::ios::binary);
  if (!in) throw InputError(file, "data file", named + " cannot be opened");
  if (start > fileSize) return;
  in.seekg(std::streamoff(start));
  auto afterLines = offsetAfterLines(in, layout.lineSkip);
  if (afterLines) *afterLines += start;
  if (!afterLines) {
    throw InputError(file, "line skip",
                     quoted + " has fewer than the " + plural(layout.lineSkip, "line") +
                         " that the header skips");
  }
  if (layout.byteSkip == -1 && layout.encoding != Encoding::Raw &&
      layout.encoding != Encoding::Unknown) {
    throw InputError(file, "byte skip",
                     std::string("a byte skip of -1 (payload at the end) needs raw encoding, "
                                 "not ") +
                         encodingName(layout.encoding));
  }
  if (payload == nullptr) return;
  const std::uint64_t payloadBytes = payload->elements * payload->elementSize;
  const std::uint64_t left = fileSize - *afterLines;

  switch (layout.encoding) {
    case Encoding::Raw: {
      const std::uint64_t skip = layout.byteSkip > 0 ? std::uint64_t(layout.byteSkip) : 0;
      if (left < payloadBytes || left - payloadBytes < skip) {
        std::string needs = std::to_string(payloadBytes) + " bytes (" +
                            plural(payload->elements, "value") + " of " +
                            plural(payload->elementSize, "byte");
        if (*afterLines > 0)
          needs += ", after " + plural(*afterLines, "byte") + " of skipped lines";
        if (skip > 0) needs += ", after a byte skip of " + std::to_string(skip);
        throw InputError(file, "size",
                         quoted + " is too short: the header needs " + needs + "), the file has " +
                             plural(fileSize, "byte"));
      }
      return;
    }
    case Encoding::Text:
    case Encoding::Hex: {
      in.ignore(std::streamsize(layout.byteSkip));
      if (layout.encoding == Encoding::Hex) {
        const std::uint64_t digitsNeeded = 2 * payloadBytes;
        std::uint64_t digits = 0;
        for (int c = in.get(); c != EOF && digits < digitsNeeded; c = in.get()) {
          if (std::isxdigit(c)) {
            ++digits;
          } else if (!std::isspace(c)) {
            throw InputError(file, "data file",
                             named +
                                 " (hex encoding) has a character that is not a hex digit "
                                 "after " +
                                 plural(digits, "digit"));
          }
        }
        if (digits < digitsNeeded) {
          throw InputError(file, "size",
                           quoted + " (hex encoding) is too short: the header needs " +
                               std::to_string(digitsNeeded) + " hex digits, the file has " +
                               std::to_string(digits));
        }
        return;
      }
      // Values are separated by white space or commas; each must start like a number, as teem
      // reads each with sscanf. A prefix is enough, so that nothing teem accepts is refused.
      std::uint64_t values = 0;
      std::string token;
      auto finishToken = [&] {
        if (token.empty()) return;
        char* end = nullptr;
        std::strtod(token.c_str(), &end);
        if (end == token.c_str()) {
          throw InputError(file, "data file",
                           named + " (text encoding): value " + std::to_string(values + 1) + " '" +
                               token.substr(0, 32) + "' is not a number");
        }
        ++values;
        token.clear();
      };
      for (int c = in.get(); c != EOF && values < payload->elements; c = in.get()) {
        if (std::isspace(c) || c == ',') {
          finishToken();
        } else if (token.size() < 256) {
          token += char(c);
        }
      }
      if (values < payload->elements) finishToken();
      if (values < payload->elements) {
        throw InputError(file, "size",
                         quoted + " (text encoding) holds " + plural(values, "value") +
                             " but the header needs " + std::to_string(payload->elements));
      }
      return;
    }
    case Encoding::Gzip:
    case Encoding::Bzip2: {
      // The magic number shows that the file is what the header says it is.
      const bool gzip = layout.encoding == Encoding::Gzip;
      const std::string magic = gzip ? std::string("\x1f\x8b") : std::string("BZh");
      const std::streampos payloadStart = in.tellg();
      std::string start(magic.size(), '\0');
      in.read(start.data(), std::streamsize(start.size()));
      if (in.gcount() != std::streamsize(magic.size()) || start != magic) {
        throw InputError(file, "encoding",
                         quoted + " is not " + encodingName(layout.encoding) +
                             " data, as the header's encoding says");
      }
      if (!gzip) return;  // ITK's teem has no bzip2 decoder: it refuses the header itself
      // teem's gzip reader leaks its stream state when inflating fails, so the stream is
      // inflated here first, as far as teem will read it (the byte skip, then the payload).
      in.clear();
      in.seekg(payloadStart);
      const std::uint64_t needed = std::uint64_t(std::max(layout.byteSkip, 0LL)) + payloadBytes;
      std::string cause;
      const std::uint64_t got = inflatedLength(in, needed, Compressed::GzipMembers, cause);
      if (!cause.empty()) {
        throw InputError(file, "data file",
                         named + " is damaged gzip data: " + cause + " after " +
                             plural(got, "byte") + " of output");
      }
      if (got < needed) {
        throw InputError(file, "size",
                         quoted + " (gzip encoding) is too short: the header needs " +
                             plural(needed, "byte") + " once inflated, it holds " +
                             plural(got, "byte"));
      }
      return;
    }
    case Encoding::Unknown: return;
  }
}

}  // namespace

namespace {

void checkDataFiles(const fs::path& header, const Payload* payload) {
  std::ifstream in(header, std::ios::binary);
  std::string magic(4, '\0');
  if (!in.read(magic.data(), 4) || magic != "NRRD") return;
  in.seekg(0);
  const DataLayout layout = parseLayout(header, in);
  if (layout.dataFiles.empty()) {
    // An attached payload: teem's own failures there are clean but for gzip's (see above).
    if (payload != nullptr && layout.understood && layout.attachedAt &&
        layout.encoding == Encoding::Gzip)
      checkOneDataFile(header, "", header, layout, payload, *layout.attachedAt);
    return;
  }
  // Each file holds an equal share of the values: teem insists on that when it parses the header.
  const std::uint64_t count = layout.dataFiles.size();
  Payload share;
  if (payload != nullptr) {
    if (!layout.understood || payload->elements % count != 0) return;
    share = Payload{payload->elements / count, payload->elementSize};
  }
  const fs::path folder = header.parent_path();
  for (const std::string& name : layout.dataFiles) {
    const fs::path dataFile = fs::path(name).is_absolute() ? fs::path(name) : folder / name;
    checkOneDataFile(header, name, dataFile, layout, payload != nullptr ? &share : nullptr);
  }
}

}  // namespace

void checkNrrdDataFilesExist(const fs::path& header) { checkDataFiles(header, nullptr); }

void checkNrrdSpacings(const fs::path& header) {
  std::ifstream in(header, std::ios::binary);
  std::string magic(4, '\0');
  if (!in.read(magic.data(), 4) || magic != "NRRD") return;
  in.seekg(0);
  const DataLayout layout = parseLayout(header, in);
  // teem reads "nan" as an unknown spacing (0 and inf it refuses itself); ITK then makes it 1,
  // which would place the volume on a grid the file does not state. Axes past the third are
  // dropped (they must have one sample), so their spacing does not matter.
  for (std::size_t axis = 0; axis < layout.spacings.size() && axis < 3; ++axis) {
    if (lower(layout.spacings[axis]).find("nan") != std::string::npos) {
      throw InputError(header.string(), "spacings",
                       "axis " + std::to_string(axis) + " has spacing '" + layout.spacings[axis] +
                           "' (unknown); idvr needs a positive, finite spacing on every axis");
    }
  }
}

void checkNrrdDataFiles(const fs::path& header, std::uint64_t elements, std::uint64_t elementSize) {
  const Payload payload{elements, elementSize};
  checkDataFiles(header, &payload);
}

}  // namespace idvr::detail
