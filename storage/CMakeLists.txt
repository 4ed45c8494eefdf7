# The model database: an interface plus the SQLite implementation, schema and migrations.
add_library(afford_storage STATIC
  schema.cc
  snapshot.cc
  sqlite_model_store.cc
  sqlite_util.cc
)
add_library(afford::storage ALIAS afford_storage)
target_include_directories(afford_storage PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(afford_storage
  PUBLIC afford::base Eigen3::Eigen absl::status absl::statusor
  PRIVATE afford_warnings SQLite::SQLite3 absl::strings)
