# Synthetic data with ground truth: demo models, procedural object families with labels by
# construction, rendered table-top scenes, marker sequences, and the pose error they are
# scored by.
# For tests, benchmarks and demo seeding; the perception pipeline never links it.
afford_library(sim
  SOURCES demo_models.cc pose_error.cc procedural_families.cc synthetic_scene.cc
          synthetic_sequence.cc
  PUBLIC afford::core
  PRIVATE opencv_core opencv_imgproc opencv_imgcodecs opencv_aruco)
