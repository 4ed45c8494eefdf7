# Part affordances (paper 001): labels from mesh files, camera motion from ArUco markers,
# pose refinement against a frame.
afford_library(parts
  SOURCES aruco_motion.cc part_label_import.cc pose_refinement.cc
  PUBLIC afford::recognition
  PRIVATE opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_aruco)
