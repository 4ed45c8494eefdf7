// Fuzz target: request conversion (server/conversions): a RecognizeRequest, RenderLabelsRequest
// or AnnotationSetup in protobuf text format, as a client could send it, turned into the
// service's types (frames decoded, transforms and options checked).

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "server/conversions.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* bytes, size_t size) {
  if (size < 1) return 0;
  const std::string text(reinterpret_cast<const char*>(bytes + 1), size - 1);
  // Parse errors are expected: silence them.
  struct Quiet : google::protobuf::io::ErrorCollector {
    void AddError(int, int, const std::string&) override {}
  } quiet;
  google::protobuf::TextFormat::Parser parser;
  parser.AllowPartialMessage(true);
  parser.RecordErrorsTo(&quiet);
  switch (bytes[0] % 3) {
    case 0: {
      affordance::v1::RecognizeRequest request;
      if (parser.ParseFromString(text, &request)) (void)afford::FromProto(request);
      break;
    }
    case 1: {
      affordance::v1::RenderLabelsRequest request;
      if (parser.ParseFromString(text, &request)) (void)afford::FromProto(request);
      break;
    }
    default: {
      affordance::v1::AnnotationSetup setup;
      if (parser.ParseFromString(text, &setup)) (void)afford::FromProto(setup);
      break;
    }
  }
  return 0;
}
