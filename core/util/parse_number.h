// Strict number parsing for user input: the whole text must be a finite number.
#pragma once

#include "util/errors.h"

#include <array>
#include <charconv>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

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

// Parses "X,Y,Z" (three finite numbers) or throws UsageError naming `what`.
inline std::array<double, 3> parse_triple(const std::string& text, const std::string& what) {
  std::vector<double> v;
  std::stringstream parts(text);
  for (std::string c; std::getline(parts, c, ',');) v.push_back(parse_double(c, what));
  if (v.size() != 3) throw UsageError(what + ": expected 3 comma-separated numbers, got '" + text + "'");
  return {v[0], v[1], v[2]};
}

}  // namespace flowscene
