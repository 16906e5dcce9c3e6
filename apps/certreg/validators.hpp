#pragma once

// Option validators for finite numbers: CLI11's PositiveNumber, NonNegativeNumber and Range
// let NaN through (every comparison with it is false) and print DBL_MAX in full.

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace certreg::app {

/// A finite number in [lowest, highest], or above lowest when `above` (lowest excluded).
inline CLI::Validator finiteNumber(double lowest, double highest, bool above,
                                   const std::string& description) {
  return CLI::Validator(
      [=](std::string& input) -> std::string {
        char* end = nullptr;
        const double value = std::strtod(input.c_str(), &end);
        const bool in_range = end != input.c_str() && *end == '\0' && std::isfinite(value) &&
                              (above ? value > lowest : value >= lowest) && value <= highest;
        return in_range ? std::string() : "Value " + input + " is not " + description;
      },
      description);
}

/// A finite number above zero.
inline CLI::Validator positiveFinite() {
  return finiteNumber(0.0, HUGE_VAL, true, "a positive finite number");
}

/// A finite number, zero or above.
inline CLI::Validator nonNegativeFinite() {
  return finiteNumber(0.0, HUGE_VAL, false, "a finite number >= 0");
}

/// A finite number in [lowest, highest].
inline CLI::Validator finiteRange(double lowest, double highest) {
  char description[80];
  std::snprintf(description, sizeof description, "a number in [%g, %g]", lowest, highest);
  return finiteNumber(lowest, highest, false, description);
}

}  // namespace certreg::app
