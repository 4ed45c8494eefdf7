// The console's pieces without a browser: the HTTP status of each gRPC code, the content
// types of its files, the assets built in, and the sequence request parser's refusals.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "console/assets.h"
#include "console/rpc_bridge.h"
#include "console/streaming_calls.h"

namespace afford {
namespace {

using ::testing::HasSubstr;

TEST(ConsoleBridge, GrpcCodesBecomeTheHttpStatusesOfGrpcGateway) {
  EXPECT_EQ(HttpStatusFor(grpc::StatusCode::OK), 200);
  EXPECT_EQ(HttpStatusFor(grpc::StatusCode::INVALID_ARGUMENT), 400);
  EXPECT_EQ(HttpStatusFor(grpc::StatusCode::FAILED_PRECONDITION), 400);
  EXPECT_EQ(HttpStatusFor(grpc::StatusCode::UNAUTHENTICATED), 401);
  EXPECT_EQ(HttpStatusFor(grpc::StatusCode::PERMISSION_DENIED), 403);
  EXPECT_EQ(HttpStatusFor(grpc::StatusCode::NOT_FOUND), 404);
  EXPECT_EQ(HttpStatusFor(grpc::StatusCode::ALREADY_EXISTS), 409);
  EXPECT_EQ(HttpStatusFor(grpc::StatusCode::RESOURCE_EXHAUSTED), 429);
  EXPECT_EQ(HttpStatusFor(grpc::StatusCode::UNAVAILABLE), 503);
  EXPECT_EQ(HttpStatusFor(grpc::StatusCode::DEADLINE_EXCEEDED), 504);
  EXPECT_EQ(HttpStatusFor(grpc::StatusCode::DATA_LOSS), 500);
  EXPECT_EQ(ErrorJson(grpc::StatusCode::NOT_FOUND, "no model named 'x'"),
            R"({"code":"NOT_FOUND","message":"no model named 'x'"})");
  EXPECT_EQ(ErrorJson(grpc::StatusCode::INVALID_ARGUMENT, "bad \xff byte"),
            "{\"code\":\"INVALID_ARGUMENT\",\"message\":\"bad \xef\xbf\xbd byte\"}");
}

TEST(ConsoleAssets, ThePageItsScriptsAndThreeJsAreBuiltIn) {
  for (const char* path : {"index.html", "app.js", "app.css", "model.js", "annotate.js",
                           "sequence.js", "three/three.module.js", "three/three.core.js",
                           "three/OrbitControls.js", "fflate/fflate.js"}) {
    const ConsoleAsset* asset = FindConsoleAsset(path);
    ASSERT_NE(asset, nullptr) << path;
    EXPECT_GT(asset->body.size(), 100u) << path;
  }
  EXPECT_EQ(FindConsoleAsset("../CMakeLists.txt"), nullptr);
  EXPECT_EQ(FindConsoleAsset(""), nullptr);
  // OrbitControls imports three.js by path: a bare 'three' needs an import map.
  EXPECT_THAT(std::string(FindConsoleAsset("three/OrbitControls.js")->body),
              HasSubstr("from './three.module.js'"));
  EXPECT_STREQ(ContentTypeOf("index.html"), "text/html; charset=utf-8");
  EXPECT_STREQ(ContentTypeOf("three/three.core.js"), "text/javascript");
  EXPECT_STREQ(ContentTypeOf("app.css"), "text/css");
  EXPECT_STREQ(ContentTypeOf("three/LICENSE"), "text/plain; charset=utf-8");
}

TEST(ConsoleSequence, RequestsAreParsedOrRefusedNamingTheEntry) {
  absl::StatusOr<std::vector<affordance::v1::AnnotateFrameRequest>> parsed = ParseAnnotationRequests(
      R"({"requests": [{"setup": {"marker_length_m": 0.05}, "frame_id": 0}, {"frame_id": "1"}]})");
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  ASSERT_EQ(parsed->size(), 2u);
  EXPECT_DOUBLE_EQ((*parsed)[0].setup().marker_length_m(), 0.05);
  EXPECT_EQ((*parsed)[1].frame_id(), 1);
  EXPECT_EQ(ParseAnnotationRequests("not json").status().message(),
            R"(the body is not {"requests": [AnnotateFrameRequest, ...]} in JSON)");
  // 200,000 arrays deep: refused before the JSON reader recurses into it.
  const std::string deep =
      R"({"requests": )" + std::string(200000, '[') + std::string(200000, ']') + "}";
  EXPECT_EQ(ParseAnnotationRequests(deep).status().message(),
            "the body nests deeper than 32 levels: not AnnotateFrameRequests");
  EXPECT_TRUE(
      ParseAnnotationRequests(
          R"({"requests": [{"setup": {"marker_dictionary": "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[\"[["}}]})")
          .ok());
  EXPECT_EQ(ParseAnnotationRequests(R"({"requests": []})").status().message(),
            "no frames to annotate: 'requests' is empty");
  EXPECT_THAT(
      std::string(
          ParseAnnotationRequests(R"({"requests": [{}, {"frame": 3}]})").status().message()),
      HasSubstr("requests[1] is not an AnnotateFrameRequest in JSON"));
}

TEST(ConsoleUpload, AMeshUploadIsAHeaderAndTheFileInBase64) {
  absl::StatusOr<MeshUpload> upload = ParseMeshUpload(
      R"({"header": {"name": "cup", "format": "ply", "up_axis": "+Y"}, "mesh": "cGx5Cg=="})");
  ASSERT_TRUE(upload.ok()) << upload.status();
  EXPECT_EQ(upload->header.name(), "cup");
  EXPECT_EQ(upload->header.up_axis(), "+Y");
  EXPECT_EQ(upload->mesh, "ply\n");
  EXPECT_EQ(ParseMeshUpload(R"({"header": {"name": "cup"}})").status().message(),
            R"(the body is not {"header": MeshHeader, "mesh": "<base64>"} in JSON)");
  EXPECT_EQ(ParseMeshUpload(R"({"header": {}, "mesh": "x", "more": 1})").status().message(),
            R"(the body is not {"header": MeshHeader, "mesh": "<base64>"} in JSON)");
  EXPECT_THAT(
      std::string(ParseMeshUpload(R"({"header": {"nme": "cup"}, "mesh": ""})").status().message()),
      HasSubstr("header is not a MeshHeader in JSON"));
  EXPECT_EQ(ParseMeshUpload(R"({"header": {}, "mesh": "***"})").status().message(),
            "mesh is not the file's bytes in base64");
}

}  // namespace
}  // namespace afford
