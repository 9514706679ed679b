/// @file
/// The one exception type of the tools' I/O and parsing layers (never thrown on the control path).
#pragma once
#include <stdexcept>
#include <string>

namespace unveil {

/// A user-facing error: its message is one line naming the file or field and the problem.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// User text (an argument, a YAML key or value) made safe to quote inside a one-line message:
/// control characters become `\n`, `\t`, `\r` or `\xNN`, and text longer than 80 characters is cut there
/// with "...". Printable text comes back unchanged.
std::string quote_for_message(const std::string& text);

}  // namespace unveil
