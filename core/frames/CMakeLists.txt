# Depth frames: decoding, validation, back-projection; PNG.
afford_library(frames
  SOURCES colour_image.cc depth_frame.cc png.cc
  PUBLIC afford::geometry
  PRIVATE PkgConfig::DEFLATE opencv_core opencv_imgcodecs opencv_calib3d)
