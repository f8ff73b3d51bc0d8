// Reading JSON input files with messages that name the file and the JSON path of every problem:
// parse errors carry line:column, unknown keys and enum values suggest the nearest valid word.
// Shared by the scene parser and the ParaView preset reader.
#pragma once

#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

namespace idvr {
class InputError;
}

namespace idvr::json_input {

// Ordered, so that volumes and presets keep file order.
using Json = nlohmann::ordered_json;

// Parses JSON text (comments allowed). Malformed text, numbers that overflow a double and
// duplicate keys are InputError(file, path, "line L, column C: ...").
Json parseText(const std::string& text, const std::string& file);
// Reads and parses a file; an unreadable file is an InputError naming it.
Json parseFile(const std::filesystem::path& path);
std::string readTextFile(const std::filesystem::path& path);

// Optimal-string-alignment (Damerau-Levenshtein) distance.
int editDistance(std::string_view a, std::string_view b);
// "; did you mean 'x'?" when some candidate is within 3 edits of `word`, else
// "; <listLabel> are: a, b, c" (or "; there are none" for an empty list).
std::string nearestHint(const std::string& word, const std::vector<std::string>& candidates,
                        const std::string& listLabel);

// "a string", "an array", ... for "expected a number, got a string".
std::string describeType(const Json& value);
// Shortest round-trip-ish text of a number for messages ("0", "1.5", "1e+20").
std::string formatNumber(double value);
// An InputError's message without its "file: field: " prefix, to re-anchor it elsewhere.
std::string bareMessage(const InputError& error);
// A JSON-pointer segment for an object key (escapes '~' and '/').
std::string pointerSegment(const std::string& key);

// A value of a parsed document with where it is, for messages.
class Node {
 public:
  Node(const Json& value, const std::string& file, std::string path = "")
      : value_(&value), file_(&file), path_(std::move(path)) {}

  const Json& json() const { return *value_; }
  const std::string& file() const { return *file_; }
  const std::string& path() const { return path_; }  // "" at the root
  std::string displayPath() const { return path_.empty() ? "/" : path_; }

  [[noreturn]] void fail(const std::string& message) const;

  // ---- objects ----
  // Requires an object whose keys are all in `allowed` (else "unknown key ..." at that key).
  void expectObject(std::initializer_list<std::string_view> allowed) const;
  bool isObject() const { return value_->is_object(); }
  bool has(std::string_view key) const;
  // Required member: "missing required key 'k'" at this object's path.
  Node operator[](std::string_view key) const;
  std::optional<Node> find(std::string_view key) const;
  // Members of an object in file order.
  std::vector<std::pair<std::string, Node>> members() const;

  // ---- arrays ----
  bool isArray() const { return value_->is_array(); }
  // Requires an array of at least `minCount` elements.
  std::vector<Node> elements(std::size_t minCount = 0) const;
  // Requires an array of exactly `count` elements.
  std::vector<Node> elementsExactly(std::size_t count) const;

  // ---- scalars (numbers are always finite: the parser rejects overflow) ----
  bool isNumber() const { return value_->is_number(); }
  bool isString() const { return value_->is_string(); }
  double number() const;
  float numberAsFloat() const;  // also rejects values outside float's range
  std::int64_t integer(std::int64_t lo, std::int64_t hi) const;
  bool boolean() const;
  std::string string() const;
  glm::dvec3 vec3() const;
  glm::vec3 floatVec3() const;  // three numbers within float range (numberAsFloat)
  glm::vec3 colour() const;     // three numbers in [0, 1]

  // Optional members with a default.
  double number(std::string_view key, double fallback) const;
  bool boolean(std::string_view key, bool fallback) const;

  // A string from a fixed vocabulary; an unknown word suggests the nearest.
  template <typename Enum>
  Enum choice(std::initializer_list<std::pair<std::string_view, Enum>> vocabulary,
              const std::string& what) const {
    const std::string word = string();
    std::vector<std::string> words;
    for (const auto& [name, value] : vocabulary) {
      if (name == word) return value;
      words.emplace_back(name);
    }
    fail("unknown " + what + " '" + word + "'" + nearestHint(word, words, "valid values"));
  }

 private:
  [[noreturn]] void failType(const char* expected) const;

  const Json* value_;
  const std::string* file_;
  std::string path_;
};

}  // namespace idvr::json_input
