// Fuzz target: depth frame decoding (core/frames) as the server does it for every request.
// Input: width (u16), height (u16), encoding (u8), depth units code (u8), then the data.

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "core/frames/depth_frame.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* bytes, size_t size) {
  if (size < 6) return 0;
  uint16_t width = 0, height = 0;
  std::memcpy(&width, bytes, 2);
  std::memcpy(&height, bytes + 2, 2);
  afford::EncodedDepthFrame frame;
  frame.camera.width_px = width;
  frame.camera.height_px = height;
  frame.camera.fx_px = frame.camera.fy_px = 525;
  frame.camera.cx_px = width / 2.0;
  frame.camera.cy_px = height / 2.0;
  frame.encoding = static_cast<afford::DepthEncoding>(bytes[4] % 4);
  static constexpr double kUnits[] = {1000, 5000, 10000, 0, -1, 1e300, 1e-300, 1};
  frame.depth_units_per_m = kUnits[bytes[5] % 8];
  frame.data = std::string_view(reinterpret_cast<const char*>(bytes + 6), size - 6);
  (void)afford::DecodeDepthFrame(frame);
  return 0;
}
