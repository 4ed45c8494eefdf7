#pragma once
// Seconds since a moment, for the timings that stages report.

#include <chrono>

namespace afford {

inline double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace afford
