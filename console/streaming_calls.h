#pragma once
// The console's two streaming calls, each made from one request body:
//   a sequence annotation (AnnotateSequence), whose answers go back one JSON line each as they
//   arrive (NDJSON), so that the page shows progress;
//     POST /api/Perception/AnnotateSequence   {"requests": [AnnotateFrameRequest, ...]}
//     -> one AnnotateFrameResponse a line, then {"status": {"code": "OK", "message": ""}}
//   and a mesh upload (AddModel), sent on in chunks.
//     POST /api/ModelAdmin/AddModel   {"header": MeshHeader, "mesh": "<base64 file bytes>"}
//     -> AddModelResponse

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "affordance/v1/affordance.pb.h"

namespace afford {

// The requests of the body; INVALID_ARGUMENT naming the entry that is not an
// AnnotateFrameRequest, or for an empty list.
absl::StatusOr<std::vector<affordance::v1::AnnotateFrameRequest>> ParseAnnotationRequests(
    const std::string& json);

// One AnnotateSequence call on `channel`: each request sent after the answer to the one before
// (the service answers frame by frame), each answer handed to `on_answer` as a JSON line
// (without the newline); false from it cancels the call.
grpc::Status StreamAnnotation(const std::shared_ptr<grpc::Channel>& channel,
                              const std::string& authorization, std::chrono::seconds deadline,
                              const std::vector<affordance::v1::AnnotateFrameRequest>& requests,
                              const std::function<bool(const std::string&)>& on_answer);

// The header and the file bytes of an upload; INVALID_ARGUMENT for anything else.
struct MeshUpload {
  affordance::v1::MeshHeader header;
  std::string mesh;
};
absl::StatusOr<MeshUpload> ParseMeshUpload(const std::string& json);

// One AddModel call: the header, then the file in chunks of `chunk_bytes`.
grpc::Status UploadMesh(const std::shared_ptr<grpc::Channel>& channel,
                        const std::string& authorization, std::chrono::seconds deadline,
                        const MeshUpload& upload, affordance::v1::AddModelResponse* response,
                        size_t chunk_bytes = 1 << 20);

}  // namespace afford
