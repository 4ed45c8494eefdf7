#pragma once
// Shared by the command-line tools (affordctl, afford): the parsed command line, error reporting,
// and the JSON shapes of models and jobs (documented in docs/cli.md; scripts read them, keep them
// stable).

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "client/affordance_client.h"
#include "client/cli_args.h"

namespace afford::ctl {

namespace pb = ::affordance::v1;
using nlohmann::json;

// Defined by each tool (affordctl, afford): its name for messages and its usage text.
extern const char kProgram[];
extern const char kUsage[];

struct Cli {
  afford::client::CliArgs args;
  bool json_output = false;
  bool quiet = false;
  std::unique_ptr<afford::client::AffordanceClient> client;
};

json Vec(const pb::Vec3& v);
// A 4x4 row-major transform as rows of numbers.
json MatrixJson(const pb::Transform& t);
// {state, source, confidence[, computed_state][, predicted_state, predicted_confidence]}.
json AffordanceValueJson(const pb::AffordanceValue& a);
json SummaryJson(const pb::ModelSummary& s);
// With stable_poses[].affordances{name: {state, source, confidence, ...}} and labels.
json ModelJson(const pb::Model& m);
// {label name: vertices} over every label; {} for a model without part labels.
json PartCountsJson(const pb::Model& m);
json JobJson(const pb::Job& job);
json ErrorJson(const grpc::Status& status);
// Prints a failed call (and with --json an {"error": ...} object) and returns exit code 1.
int Fail(const Cli& cli, const std::string& what, const grpc::Status& status);
// Prints the message and the usage text, returns exit code 2.
int Usage(const std::string& message);
// --server, else $AFFORD_SERVER, else the client's default (127.0.0.1:50051).
std::string ServerAddress(const Cli& cli);
// The connection options: ServerAddress, the token from --token-file FILE, else $AFFORD_TOKEN
// (never from argv: a command line is visible to every user), TLS from --tls-ca FILE and, for
// mutual TLS, --tls-cert FILE --tls-key FILE. False with `error` for unreadable files or
// --token.
bool ConnectionOptions(const Cli& cli, afford::client::ClientOptions& options, std::string& error);
// The usage lines of those options, shared by the tools.
extern const char kConnectionUsage[];
void PrintModelText(const pb::Model& m);
bool ReadFile(const std::filesystem::path& path, std::string& out, std::string& error);
bool WriteBytes(const std::string& path, const std::string& bytes);
// --NAME as a finite number into `out` (left unset when absent); false with `error` otherwise.
// A whole decimal integer; false for anything else ("12x", "", out of range).
bool ParseInt64(const std::string& s, int64_t& out);
bool ParseNumber(const Cli& cli, const std::string& name, std::optional<double>& out,
                 std::string& error);
// Reads {"objects": [{"model": NAME, "camera_from_object": 4x4 rows}, ...]}: what
// `afford recognize --json` prints, or poses written by hand or by `affordctl annotate`.
bool ReadPosedModels(const std::string& path,
                     google::protobuf::RepeatedPtrField<pb::PosedModel>* out, std::string& error);
std::string Lower(std::string s);
std::string ExtensionOf(const std::filesystem::path& path);

// "rollable", ... for the API enum; empty for an unknown value.
std::string AffordanceName(pb::Affordance a);
// The API enum for a name; AFFORDANCE_UNSPECIFIED for an unknown one.
pb::Affordance AffordanceFromName(const std::string& name);
std::string StateName(pb::AffordanceState s);    // available, hidden, absent
std::string SourceName(pb::AffordanceSource s);  // label, predicted, computed, estimated
std::string JobStateName(pb::JobState s);        // queued, running, ...

// The learning commands (affordctl_learning.cc).
int Label(Cli& cli);
int LabelImport(Cli& cli);
int Train(Cli& cli);
int Jobs(Cli& cli);
int JobCancel(Cli& cli);
int Classifiers(Cli& cli);

// Part affordances (affordctl_parts.cc).
int ModelParts(Cli& cli);
int EvalSegmentation(Cli& cli);
// annotate first | sequence (affordctl_annotate.cc).
int Annotate(Cli& cli);
// Sets header.part_labels from --parts-property / --parts-colours / --parts-file.
bool ApplyPartLabelOptions(const Cli& cli, pb::MeshHeader& header, std::string& error);

}  // namespace afford::ctl
