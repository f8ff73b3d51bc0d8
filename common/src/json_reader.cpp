#include "json_reader.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "idvr/error.hpp"

namespace idvr::json_input {

namespace {

// How deep arrays and objects may nest: a scene needs 6 levels, a ParaView preset 3.
constexpr std::size_t kMaxJsonDepth = 100;

// A JSON path for a message, at most kShownSegments segments: deeper ones are elided, with the
// depth said ("/a/0/b/.../(100 levels)"), and a long key is cut.
std::string shownPath(const std::string& path) {
  constexpr std::size_t kShownSegments = 8, kSegmentChars = 64;
  std::vector<std::string> segments;
  for (std::size_t at = 0; at < path.size();) {
    const std::size_t next = path.find('/', at + 1);
    segments.push_back(path.substr(at, next == std::string::npos ? std::string::npos : next - at));
    at = next == std::string::npos ? path.size() : next;
  }
  std::string shown;
  for (std::size_t k = 0; k < segments.size() && k < kShownSegments; ++k)
    shown += segments[k].size() > kSegmentChars ? segments[k].substr(0, kSegmentChars) + "..."
                                                : segments[k];
  if (segments.size() > kShownSegments)
    shown += "/.../(" + std::to_string(segments.size()) + " levels)";
  return shown;
}

// Builds the DOM through nlohmann's own builder while tracking the JSON path, so that a parse
// error (and a duplicate key, which nlohmann would silently overwrite) can name where it is.
class TrackingSax {
 public:
  explicit TrackingSax(Json& result) : dom_(result, false) {}

  bool null() { return begin() && dom_.null() && done(); }
  bool boolean(bool v) { return begin() && dom_.boolean(v) && done(); }
  bool number_integer(Json::number_integer_t v) {
    return begin() && dom_.number_integer(v) && done();
  }
  bool number_unsigned(Json::number_unsigned_t v) {
    return begin() && dom_.number_unsigned(v) && done();
  }
  bool number_float(Json::number_float_t v, const Json::string_t& s) {
    return begin() && dom_.number_float(v, s) && done();
  }
  bool string(Json::string_t& v) { return begin() && dom_.string(v) && done(); }
  bool binary(Json::binary_t& v) { return begin() && dom_.binary(v) && done(); }
  bool start_object(std::size_t n) {
    begin();
    if (tooDeep()) return false;
    frames_.push_back({true, "", 0, true, {}});
    return dom_.start_object(n);
  }
  bool key(Json::string_t& k) {
    Frame& frame = frames_.back();
    frame.key = k;
    frame.done = false;
    if (!frame.keys.insert(k).second) {
      duplicateKey_ = true;
      return false;
    }
    return dom_.key(k);
  }
  bool end_object() {
    frames_.pop_back();
    return dom_.end_object() && done();
  }
  bool start_array(std::size_t n) {
    begin();
    if (tooDeep()) return false;
    frames_.push_back({false, "", 0, true, {}});
    return dom_.start_array(n);
  }
  bool end_array() {
    frames_.pop_back();
    return dom_.end_array() && done();
  }
  template <typename Exception>
  bool parse_error(std::size_t position, const std::string& token, const Exception& error) {
    errorPosition_ = position;
    errorToken_ = token;
    errorId_ = error.id;
    errorText_ = error.what();
    return false;
  }

  // The JSON pointer of the value being parsed when parsing stopped: the member or element in
  // progress, or, between members, the next element of an array or the object itself.
  std::string currentPath() const {
    std::string path;
    for (const Frame& f : frames_) {
      if (f.object) {
        if (!f.done) path += "/" + pointerSegment(f.key);
      } else if (!f.done) {
        path += "/" + std::to_string(f.count - 1);
      } else if (&f == &frames_.back()) {
        path += "/" + std::to_string(f.count);
      }
    }
    return path;
  }

  bool duplicateKey() const { return duplicateKey_; }
  bool nestedTooDeep() const { return nestedTooDeep_; }
  const std::string& lastKey() const { return frames_.back().key; }
  std::size_t errorPosition() const { return errorPosition_; }
  const std::string& errorToken() const { return errorToken_; }
  int errorId() const { return errorId_; }
  const std::string& errorText() const { return errorText_; }

 private:
  struct Frame {
    bool object;
    std::string key;    // objects: the key of the latest member
    std::size_t count;  // arrays: elements started so far
    bool done;          // the latest member or element is complete
    std::set<std::string> keys;
  };
  // Arrays and objects nested deeper than kMaxJsonDepth stop the parse: the DOM and the JSON
  // path of a message would grow with them (100 000 levels made a 200 KB path).
  bool tooDeep() {
    if (frames_.size() < kMaxJsonDepth) return false;
    nestedTooDeep_ = true;
    return true;
  }
  bool begin() {
    if (!frames_.empty() && !frames_.back().object) {
      ++frames_.back().count;
      frames_.back().done = false;
    }
    return true;
  }
  bool done() {
    if (!frames_.empty()) frames_.back().done = true;
    return true;
  }

  nlohmann::detail::json_sax_dom_parser<Json> dom_;
  std::vector<Frame> frames_;
  bool duplicateKey_ = false;
  bool nestedTooDeep_ = false;
  std::size_t errorPosition_ = 0;
  std::string errorToken_;
  int errorId_ = 0;
  std::string errorText_;
};

std::string lineColumn(const std::string& text, std::size_t position) {
  // nlohmann reports the number of characters read; the offending one is the last of them.
  const std::size_t offset = std::min(position > 0 ? position - 1 : 0, text.size());
  std::size_t line = 1, lineStart = 0;
  for (std::size_t i = 0; i < offset; ++i) {
    if (text[i] == '\n') {
      ++line;
      lineStart = i + 1;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(offset - lineStart + 1);
}

// nlohmann's text without its "[json.exception...] parse error at line 1, column 2: " prefix.
std::string bareParseMessage(const std::string& what) {
  std::string s = what;
  if (const auto bracket = s.find("] "); s.rfind("[json.exception", 0) == 0 && bracket != s.npos)
    s = s.substr(bracket + 2);
  if (s.rfind("parse error", 0) == 0) {
    if (const auto colon = s.find(": "); colon != s.npos) s = s.substr(colon + 2);
  }
  return s;
}

}  // namespace

Json parseText(const std::string& text, const std::string& file) {
  Json result;
  TrackingSax sax(result);
  const bool ok = Json::sax_parse(text, &sax, nlohmann::detail::input_format_t::json,
                                  /*strict=*/true, /*ignore_comments=*/true);
  if (ok) return result;
  if (sax.duplicateKey())
    throw InputError(file, shownPath(sax.currentPath()),
                     "duplicate key '" + sax.lastKey() + "' (each key may appear once)");
  if (sax.nestedTooDeep())
    throw InputError(file, shownPath(sax.currentPath()),
                     "arrays and objects are nested more than " + std::to_string(kMaxJsonDepth) +
                         " levels deep; that is the limit");
  std::string message = lineColumn(text, sax.errorPosition()) + ": ";
  if (sax.errorId() == 406)
    message += "number " + sax.errorToken() + " is out of range (not a finite number)";
  else
    message += bareParseMessage(sax.errorText());
  const std::string path = shownPath(sax.currentPath());
  throw InputError(file, path.empty() ? "/" : path, message);
}

std::string readTextFile(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InputError(path.string(), "", "is a folder, expected a file");
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw InputError(path.string(), "",
                     errno != 0 ? "cannot open file: " + std::string(std::strerror(errno))
                                : std::string("cannot open file"));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw InputError(path.string(), "", "cannot read file");
  return buffer.str();
}

Json parseFile(const std::filesystem::path& path) {
  return parseText(readTextFile(path), path.string());
}

int editDistance(std::string_view a, std::string_view b) {
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::vector<int>> d(n + 1, std::vector<int>(m + 1, 0));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = int(i);
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = int(j);
  for (std::size_t i = 1; i <= n; ++i) {
    for (std::size_t j = 1; j <= m; ++j) {
      const int cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  }
  return d[n][m];
}

std::string nearestHint(const std::string& word, const std::vector<std::string>& candidates,
                        const std::string& listLabel) {
  // A word that begins one or more names is most likely one of them cut short ("mimp").
  std::vector<std::string> extending;
  if (word.size() >= 2)
    for (const std::string& c : candidates)
      if (c.size() > word.size() && c.compare(0, word.size(), word) == 0) extending.push_back(c);
  if (!extending.empty() && extending.size() <= 3) {
    std::string names;
    for (std::size_t i = 0; i < extending.size(); ++i)
      names += (i == 0 ? "'" : (i + 1 == extending.size() ? " or '" : ", '")) + extending[i] + "'";
    return "; did you mean " + names + "?";
  }
  const std::string* best = nullptr;
  int bestDistance = std::numeric_limits<int>::max();
  for (const std::string& c : candidates) {
    const int d = editDistance(word, c);
    if (d < bestDistance) {
      bestDistance = d;
      best = &c;
    }
  }
  if (best && bestDistance <= 3) return "; did you mean '" + *best + "'?";
  if (candidates.empty()) return "; there are none";
  std::string list;
  for (const std::string& c : candidates) list += (list.empty() ? "" : ", ") + c;
  return "; " + listLabel + " are: " + list;
}

std::string describeType(const Json& value) {
  switch (value.type()) {
    case Json::value_t::null: return "null";
    case Json::value_t::object: return "an object";
    case Json::value_t::array: return "an array";
    case Json::value_t::string: return "a string";
    case Json::value_t::boolean: return "a boolean";
    case Json::value_t::number_integer:
    case Json::value_t::number_unsigned:
    case Json::value_t::number_float: return "a number";
    default: return "an unsupported value";
  }
}

std::string formatNumber(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.10g", value);
  return buffer;
}

std::string bareMessage(const InputError& error) {
  std::string prefix;
  if (!error.file().empty()) prefix += error.file();
  if (!error.field().empty()) prefix += (prefix.empty() ? "" : ": ") + error.field();
  if (!prefix.empty()) prefix += ": ";
  const std::string what = error.what();
  return what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what;
}

std::string pointerSegment(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~')
      out += "~0";
    else if (c == '/')
      out += "~1";
    else
      out += c;
  }
  return out;
}

void Node::fail(const std::string& message) const {
  throw InputError(*file_, displayPath(), message);
}

void Node::failType(const char* expected) const {
  fail(std::string("expected ") + expected + ", got " + describeType(*value_));
}

void Node::expectObject(std::initializer_list<std::string_view> allowed) const {
  if (!value_->is_object()) failType("an object");
  for (const auto& item : value_->items()) {
    const std::string& key = item.key();
    if (std::find(allowed.begin(), allowed.end(), key) != allowed.end()) continue;
    std::vector<std::string> valid(allowed.begin(), allowed.end());
    Node(item.value(), *file_, path_ + "/" + pointerSegment(key))
        .fail("unknown key '" + key + "'" + nearestHint(key, valid, "valid keys"));
  }
}

bool Node::has(std::string_view key) const { return value_->is_object() && value_->contains(key); }

Node Node::operator[](std::string_view key) const {
  if (!value_->is_object()) failType("an object");
  const auto it = value_->find(key);
  if (it == value_->end()) fail("missing required key '" + std::string(key) + "'");
  return Node(*it, *file_, path_ + "/" + pointerSegment(std::string(key)));
}

std::optional<Node> Node::find(std::string_view key) const {
  if (!value_->is_object()) failType("an object");
  const auto it = value_->find(key);
  if (it == value_->end()) return std::nullopt;
  return Node(*it, *file_, path_ + "/" + pointerSegment(std::string(key)));
}

std::vector<std::pair<std::string, Node>> Node::members() const {
  if (!value_->is_object()) failType("an object");
  std::vector<std::pair<std::string, Node>> out;
  for (const auto& item : value_->items())
    out.emplace_back(item.key(),
                     Node(item.value(), *file_, path_ + "/" + pointerSegment(item.key())));
  return out;
}

std::vector<Node> Node::elements(std::size_t minCount) const {
  if (!value_->is_array()) failType("an array");
  if (value_->size() < minCount)
    fail("expected at least " + std::to_string(minCount) + " element" + (minCount == 1 ? "" : "s") +
         ", got " + std::to_string(value_->size()));
  std::vector<Node> out;
  out.reserve(value_->size());
  for (std::size_t i = 0; i < value_->size(); ++i)
    out.emplace_back((*value_)[i], *file_, path_ + "/" + std::to_string(i));
  return out;
}

std::vector<Node> Node::elementsExactly(std::size_t count) const {
  if (!value_->is_array()) failType("an array");
  if (value_->size() != count)
    fail("expected an array of " + std::to_string(count) + " elements, got " +
         std::to_string(value_->size()));
  return elements();
}

double Node::number() const {
  if (!value_->is_number()) failType("a number");
  const double v = value_->get<double>();
  // The parser rejects overflowing literals; a huge integer still converts finitely.
  if (!std::isfinite(v)) fail("expected a finite number");
  return v;
}

float Node::numberAsFloat() const {
  const double v = number();
  if (std::abs(v) > double(std::numeric_limits<float>::max()))
    fail(formatNumber(v) + " is out of range for a 32-bit float");
  return float(v);
}

std::int64_t Node::integer(std::int64_t lo, std::int64_t hi) const {
  if (!value_->is_number()) failType("an integer");
  double asDouble = value_->get<double>();
  std::int64_t v = 0;
  if (value_->is_number_unsigned()) {
    const auto u = value_->get<std::uint64_t>();
    if (u > std::uint64_t(std::numeric_limits<std::int64_t>::max()))
      fail("integer " + std::to_string(u) + " is out of range [" + std::to_string(lo) + ", " +
           std::to_string(hi) + "]");
    v = std::int64_t(u);
  } else if (value_->is_number_integer()) {
    v = value_->get<std::int64_t>();
  } else {
    if (asDouble != std::floor(asDouble))
      fail("expected an integer, got " + formatNumber(asDouble));
    if (!(std::abs(asDouble) < 9.0e18))
      fail("integer " + formatNumber(asDouble) + " is out of range [" + std::to_string(lo) + ", " +
           std::to_string(hi) + "]");
    v = std::int64_t(asDouble);
  }
  if (v < lo || v > hi)
    fail("expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
         std::to_string(v));
  return v;
}

bool Node::boolean() const {
  if (!value_->is_boolean()) failType("a boolean");
  return value_->get<bool>();
}

std::string Node::string() const {
  if (!value_->is_string()) failType("a string");
  return value_->get<std::string>();
}

glm::dvec3 Node::vec3() const {
  if (!value_->is_array()) failType("an array of 3 numbers");
  const std::vector<Node> e = elementsExactly(3);
  return {e[0].number(), e[1].number(), e[2].number()};
}

glm::vec3 Node::floatVec3() const {
  if (!value_->is_array()) failType("an array of 3 numbers");
  const std::vector<Node> e = elementsExactly(3);
  return {e[0].numberAsFloat(), e[1].numberAsFloat(), e[2].numberAsFloat()};
}

glm::vec3 Node::colour() const {
  if (!value_->is_array()) failType("an array of 3 numbers in [0, 1]");
  const std::vector<Node> e = elementsExactly(3);
  glm::vec3 c;
  for (int i = 0; i < 3; ++i) {
    const double v = e[i].number();
    if (v < 0.0 || v > 1.0)
      e[i].fail("colour components must be in [0, 1], got " + formatNumber(v));
    c[i] = float(v);
  }
  return c;
}

double Node::number(std::string_view key, double fallback) const {
  const auto n = find(key);
  return n ? n->number() : fallback;
}

bool Node::boolean(std::string_view key, bool fallback) const {
  const auto n = find(key);
  return n ? n->boolean() : fallback;
}

}  // namespace idvr::json_input
