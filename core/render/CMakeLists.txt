# The software rasteriser, pose pictures, part-label images, recognition overlays.
afford_library(render
  SOURCES label_render.cc pose_render.cc rasterizer.cc recognition_overlay.cc
  PUBLIC afford::frames afford::stable_poses
  PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)
