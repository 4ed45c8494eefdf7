#include "console/annotation_stream.h"

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "affordance/v1/affordance.grpc.pb.h"

namespace afford {

namespace pb = affordance::v1;

namespace {

// An AnnotateFrameRequest nests a few levels; a hostile body nests thousands, which would cost
// the JSON reader its stack.
constexpr int kMaxJsonDepth = 32;

// How deep `json`'s arrays and objects nest (brackets inside strings do not count).
int JsonDepth(const std::string& json) {
  int depth = 0, deepest = 0;
  bool in_string = false;
  for (size_t i = 0; i < json.size(); ++i) {
    const char c = json[i];
    if (in_string) {
      if (c == '\\')
        ++i;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

}  // namespace

absl::StatusOr<std::vector<pb::AnnotateFrameRequest>> ParseAnnotationRequests(
    const std::string& json) {
  if (JsonDepth(json) > kMaxJsonDepth) {
    return absl::InvalidArgumentError(absl::StrCat("the body nests deeper than ", kMaxJsonDepth,
                                                   " levels: not AnnotateFrameRequests"));
  }
  const nlohmann::json body = nlohmann::json::parse(json, nullptr, false);
  if (body.is_discarded() || !body.is_object() || !body.contains("requests") ||
      !body["requests"].is_array()) {
    return absl::InvalidArgumentError(
        "the body is not {\"requests\": [AnnotateFrameRequest, ...]} in JSON");
  }
  if (body["requests"].empty()) {
    return absl::InvalidArgumentError("no frames to annotate: 'requests' is empty");
  }
  std::vector<pb::AnnotateFrameRequest> requests(body["requests"].size());
  google::protobuf::util::JsonParseOptions strict;
  strict.ignore_unknown_fields = false;
  for (size_t i = 0; i < requests.size(); ++i) {
    if (const auto parsed = google::protobuf::util::JsonStringToMessage(body["requests"][i].dump(),
                                                                        &requests[i], strict);
        !parsed.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "requests[", i,
          "] is not an AnnotateFrameRequest in JSON: ", std::string(parsed.message())));
    }
  }
  return requests;
}

grpc::Status StreamAnnotation(const std::shared_ptr<grpc::Channel>& channel,
                              const std::string& authorization, std::chrono::seconds deadline,
                              const std::vector<pb::AnnotateFrameRequest>& requests,
                              const std::function<bool(const std::string&)>& on_answer) {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + deadline);
  if (!authorization.empty()) context.AddMetadata("authorization", authorization);
  std::unique_ptr<pb::Perception::Stub> stub = pb::Perception::NewStub(channel);
  auto stream = stub->AnnotateSequence(&context);
  google::protobuf::util::JsonPrintOptions print;
  print.preserve_proto_field_names = true;
  print.always_print_primitive_fields = true;
  pb::AnnotateFrameResponse answer;
  for (const pb::AnnotateFrameRequest& request : requests) {
    if (!stream->Write(request) || !stream->Read(&answer)) break;
    std::string line;
    if (!google::protobuf::util::MessageToJsonString(answer, &line, print).ok() ||
        !on_answer(line)) {
      context.TryCancel();
      break;
    }
  }
  stream->WritesDone();
  while (stream->Read(&answer)) {
  }
  return stream->Finish();
}

}  // namespace afford
