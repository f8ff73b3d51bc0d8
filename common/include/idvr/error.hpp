// Errors that cross the library boundary. Input problems (a file, a scene field, a CLI argument)
// are InputError and map to exit code 2; failures while rendering are RenderError (exit 1).
// The per-sample loops never throw: everything they could trip on is validated before rendering.
#pragma once

#include <stdexcept>
#include <string>

namespace idvr {

class InputError : public std::runtime_error {
 public:
  // file: the file the problem is in (may be empty for CLI arguments);
  // field: the JSON path ("/objects/2/importance"), header key or argument name (may be empty).
  InputError(std::string file, std::string field, const std::string& message)
      : std::runtime_error(compose(file, field, message)),
        file_(std::move(file)),
        field_(std::move(field)),
        message_(message) {}

  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }
  // What is wrong, without the file and the field (what() has all three).
  const std::string& message() const { return message_; }

 private:
  static std::string compose(const std::string& file, const std::string& field,
                             const std::string& message) {
    std::string out;
    if (!file.empty()) out += file;
    if (!field.empty()) out += (out.empty() ? "" : ": ") + field;
    if (!out.empty()) out += ": ";
    return out + message;
  }
  std::string file_;
  std::string field_;
  std::string message_;
};

class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Exit codes shared by both command-line programs.
inline constexpr int kExitOk = 0;
inline constexpr int kExitRenderFailed = 1;
inline constexpr int kExitBadInput = 2;

}  // namespace idvr
