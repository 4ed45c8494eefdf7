#pragma once
// Whether this build is instrumented by a sanitizer. AddressSanitizer's and ThreadSanitizer's
// shadow memory reserves terabytes of address space, so an address-space limit (RLIMIT_AS)
// cannot be applied to a process they instrument: the isolated mesh analysis runs without its
// memory limit there (under ThreadSanitizer the analysis child crashed on every mesh).

namespace afford {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
inline constexpr bool kUnderShadowMemorySanitizer = true;
#else
inline constexpr bool kUnderShadowMemorySanitizer = false;
#endif

}  // namespace afford
