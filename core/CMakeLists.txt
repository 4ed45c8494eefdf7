# The perception and learning pipeline, one library per folder. Knows nothing of gRPC or
# SQLite. Each folder may use only the ones above it in this list.
add_subdirectory(base)
add_subdirectory(logging)
add_subdirectory(geometry)
add_subdirectory(frames)
add_subdirectory(stable_poses)
add_subdirectory(render)
add_subdirectory(affordance)
add_subdirectory(recognition)
add_subdirectory(parts)

# Everything of core, for link lines that want all of it (tests, benches).
add_library(afford_core INTERFACE)
add_library(afford::core ALIAS afford_core)
target_link_libraries(afford_core INTERFACE afford::base afford::logging afford::geometry afford::frames
  afford::render afford::stable_poses afford::affordance afford::recognition afford::parts)
