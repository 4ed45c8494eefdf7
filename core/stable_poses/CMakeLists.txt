# Stable poses with their probabilities and tipping angles; a mesh's whole analysis.
afford_library(stable_poses
  SOURCES model_analysis.cc pose_groups.cc stable_poses.cc
  PUBLIC afford::geometry
  PRIVATE OpenSSL::Crypto)
