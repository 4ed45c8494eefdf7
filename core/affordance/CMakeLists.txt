# Object-level affordances: vocabulary and label rules, pose descriptors, classifiers.
afford_library(affordance
  SOURCES affordance_learning.cc affordances.cc pose_descriptors.cc reorientation.cc
  PUBLIC afford::stable_poses
  PRIVATE opencv_core opencv_ml)
