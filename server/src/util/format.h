// Small formatting helpers for messages and reports.
#pragma once

#include <cstdint>
#include <string>

namespace rs {

// "35.2 MB", "512 B": decimal units, for humans.
std::string formatBytes(uint64_t bytes);

// Shortest round-trip-ish decimal for a double (no trailing zeros): 0.5, 1e-06, 301.
std::string formatNumber(double value);

}  // namespace rs
