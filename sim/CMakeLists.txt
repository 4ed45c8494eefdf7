# Synthetic data with ground truth: demo models, rendered table-top scenes, marker sequences.
# For tests, benchmarks and demo seeding; the perception pipeline never links it.
afford_library(sim
  SOURCES demo_models.cc synthetic_scene.cc synthetic_sequence.cc
  PUBLIC afford::core
  PRIVATE opencv_core opencv_imgproc opencv_imgcodecs opencv_aruco)
