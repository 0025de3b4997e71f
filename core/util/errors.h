// The typed exceptions thrown at flowscene's API boundaries.
//
// Hot loops return a status instead (a streamline ends with a recorded reason).
// Only main() turns these into exit codes: UsageError -> 2, everything else -> 1.
#pragma once

#include <stdexcept>
#include <string>

namespace flowscene {

// An error message is one line: text quoted from a bad file (a name, an
// attribute, a library's message about it) may hold newlines or other control
// characters, which become '?'.
inline std::string one_line(std::string message) {
  for (char& c : message)
    if (static_cast<unsigned char>(c) < 32 || c == 127) c = '?';
  return message;
}

// The user asked for something malformed: a bad option, an unknown built-in, a
// field spec that does not parse. Exit code 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An input file is missing or wrong. The message names the file and the place
// (line, key or byte offset) and the problem. Exit code 1.
class InputError : public std::runtime_error {
 public:
  InputError(const std::string& file, const std::string& place, const std::string& problem)
      : std::runtime_error(one_line(file + (place.empty() ? "" : ":" + place) + ": " + problem)) {}
};

// Something failed while running: an external renderer, a write. Exit code 1.
class RunError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace flowscene
