# The perception and learning pipeline. Knows nothing of gRPC or SQLite.
add_library(afford_core STATIC
  affordance_learning.cc
  affordances.cc
  aruco_motion.cc
  convex_hull.cc
  depth_frame.cc
  frame_verification.cc
  mass_properties.cc
  label_render.cc
  mesh.cc
  mesh_io.cc
  model_analysis.cc
  part_labels.cc
  png.cc
  point_alignment.cc
  pose_descriptors.cc
  pose_refinement.cc
  pose_render.cc
  procedural_meshes.cc
  rasterizer.cc
  recognition_overlay.cc
  scene_segmentation.cc
  stable_poses.cc
  surface_sampling.cc
  synthetic_scene.cc
  synthetic_sequence.cc
  view_recognition.cc
)
add_library(afford::core ALIAS afford_core)
target_include_directories(afford_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(afford_core
  PUBLIC Eigen3::Eigen absl::status absl::statusor absl::strings
  PRIVATE afford_warnings assimp::assimp PkgConfig::QHULL PkgConfig::DEFLATE ${OpenCV_LIBS} OpenSSL::Crypto
          OpenMP::OpenMP_CXX ${PCL_LIBRARIES})
# PCL stays inside core's .cc files (compile time): its include path is private.
target_include_directories(afford_core SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(afford_core PRIVATE ${PCL_DEFINITIONS})
# Eigen's SSE loads inside PCL's templates trip GCC 12's -Warray-bounds (false positive).
set_source_files_properties(view_recognition.cc PROPERTIES COMPILE_OPTIONS -Wno-array-bounds)
