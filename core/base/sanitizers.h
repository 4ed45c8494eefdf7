#pragma once
// Whether this build is instrumented by a sanitizer. AddressSanitizer's shadow memory reserves
// terabytes of address space, so an address-space limit (RLIMIT_AS) cannot be applied to a
// process it instruments: the isolated mesh analysis runs without its memory limit there.

namespace afford {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kUnderAddressSanitizer = true;
#else
inline constexpr bool kUnderAddressSanitizer = false;
#endif

// Whether any sanitizer that slows the program several times instruments this build (address
// or thread): waits for a server to come up are longer there.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
inline constexpr bool kUnderSlowSanitizer = true;
#else
inline constexpr bool kUnderSlowSanitizer = false;
#endif

}  // namespace afford
