# The application, free of gRPC: registration, the learner, the view catalogue, recognition of
# frames, label images, annotation, the caches. The gRPC services and any other front end call it.
afford_library(service
  SOURCES affordance_learner.cc affordance_state.cc annotation.cc frame_admission.cc label_images.cc isolated_analysis.cc model_meshes.cc
          model_records.cc recognition.cc registration.cc serving_models.cc snapshots.cc
          view_catalog.cc
  PUBLIC afford::core afford::storage
  PRIVATE afford::sim nlohmann_json::nlohmann_json)
