# Meshes and their files, hull, mass properties, sampling, primitives, nearest points, boxes,
# the camera model, part label vocabulary, vertex properties and surface colours of mesh files
# (and of an OBJ's materials and textures).
afford_library(geometry
  SOURCES camera.cc convex_hull.cc file_vertices.cc mass_properties.cc mesh.cc mesh_colours.cc
          mesh_io.cc nearest_points.cc obj_materials.cc oriented_box.cc part_labels.cc primitives.cc
          surface_sampling.cc texture_image.cc
  PUBLIC afford::base Eigen3::Eigen absl::strings
  PRIVATE assimp::assimp PkgConfig::QHULL nlohmann_json::nlohmann_json opencv_core
          opencv_imgcodecs)
