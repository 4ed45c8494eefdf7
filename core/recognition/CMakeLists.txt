# Recognition of modelled objects in depth frames (paper 000 §IV), one file per stage:
#   segmentation       the support plane and the clusters above it
#   view_descriptors   CVFH / VFH / ESF signatures of a partial view
#   roll_histogram     the camera roll histogram (CRH) of a view
#   model_views        a model's rendered views, stored and indexed
#   model_measures     a model's shape and sizes, measured once
#   matching           a cluster's signatures against the catalogue
#   coarse_alignment   roll-aligned candidate poses ranked by overlap
#   icp                rigid and planar ICP
#   verification       a pose against the frame (free space, support) or a cloud
#   set_down           the best pose set down in stable poses
#   pose_search        an unsure cluster searched in stable poses
#   size_prior         the models a cluster's size allows
#   symmetry           the axes a model is round about
#   stacking           where a cluster may be one object standing on another
#   convex_parts       a cluster of touching objects cut at its concave creases
#   frame_context      the frame and the steps the stages share (refine and verify)
#   frame_recognition  the whole, in rounds that split touching objects
#   confidence         the probability that an answer is right, calibrated
#   colour_check       a model's colours against the frame's colour image
afford_library(recognition
  SOURCES coarse_alignment.cc colour_check.cc confidence.cc convex_parts.cc frame_context.cc
          frame_recognition.cc icp.cc matching.cc model_measures.cc model_views.cc parallel.cc pose_search.cc
          roll_histogram.cc segmentation.cc set_down.cc size_prior.cc stacking.cc symmetry.cc
          verification.cc view_descriptors.cc
  PUBLIC afford::frames afford::render afford::stable_poses
  PRIVATE opencv_core opencv_calib3d OpenMP::OpenMP_CXX ${PCL_LIBRARIES})
# PCL stays inside the .cc files (and the folder's internal pcl_cloud.h): its include path is
# private.
target_include_directories(afford_recognition SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(afford_recognition PRIVATE ${PCL_DEFINITIONS})
# Eigen's SSE loads inside PCL's templates trip GCC 12's -Warray-bounds (false positive).
set_source_files_properties(view_descriptors.cc coarse_alignment.cc PROPERTIES COMPILE_OPTIONS
                            -Wno-array-bounds)
