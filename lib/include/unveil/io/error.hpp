// The one exception type of the tools' I/O and parsing layers (never thrown on the control path).
#pragma once
#include <stdexcept>
#include <string>

namespace unveil {

/// A user-facing error: its message is one line naming the file or field and the problem.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace unveil
