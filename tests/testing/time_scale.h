#pragma once
// The waits the tests set are for a plain build. A sanitizer build runs many times slower
// (AddressSanitizer a few times, ThreadSanitizer tens of times), so every wait a test sets for
// something to happen (a server to come up, a command or a job to end, a child to start) is
// multiplied by the build's factor. tests/CMakeLists.txt sets it, with ctest's time limits.

#include <chrono>

namespace afford::testing {

#ifndef AFFORD_TEST_TIME_SCALE
#error "AFFORD_TEST_TIME_SCALE is set by tests/CMakeLists.txt for every test target"
#endif
inline constexpr int kTimeScale = AFFORD_TEST_TIME_SCALE;

// `wait` as long as this build needs it.
template <class Rep, class Period>
constexpr std::chrono::duration<Rep, Period> Scaled(std::chrono::duration<Rep, Period> wait) {
  return wait * kTimeScale;
}

// The moment `wait` (scaled) from now.
template <class Rep, class Period>
std::chrono::steady_clock::time_point DeadlineIn(std::chrono::duration<Rep, Period> wait) {
  return std::chrono::steady_clock::now() +
         std::chrono::duration_cast<std::chrono::steady_clock::duration>(Scaled(wait));
}

}  // namespace afford::testing
