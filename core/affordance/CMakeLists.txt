# Object-level affordances: vocabulary and label rules, computed evidence, pose descriptors,
# classifiers.
afford_library(affordance
  SOURCES affordance_learning.cc affordances.cc computed_evidence.cc fill.cc observed_shape.cc
          observed_shape_model.cc pose_descriptors.cc reorientation.cc
  PUBLIC afford::stable_poses
  PRIVATE opencv_core opencv_imgproc opencv_ml)
