// Strict number parsing for user input: the whole text must be a finite number.
#pragma once

#include "util/errors.h"

#include <charconv>
#include <cmath>
#include <string>

namespace flowscene {

// Parses text as a finite double or throws UsageError naming `what`.
inline double parse_double(const std::string& text, const std::string& what) {
  double value = 0;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc() || ptr != end || !std::isfinite(value))
    throw UsageError(what + ": '" + text + "' is not a finite number");
  return value;
}

}  // namespace flowscene
