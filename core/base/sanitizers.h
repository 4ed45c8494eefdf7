#pragma once
// Whether this build is instrumented by AddressSanitizer. Its shadow memory reserves terabytes
// of address space, so an address-space limit (RLIMIT_AS) cannot be applied to a process it
// instruments: the isolated mesh analysis runs without its memory limit there.

namespace afford {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kUnderAddressSanitizer = true;
#else
inline constexpr bool kUnderAddressSanitizer = false;
#endif

}  // namespace afford
