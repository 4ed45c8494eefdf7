#include "client/affordctl_common.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>

namespace afford::ctl {

namespace fs = std::filesystem;
using afford::client::StatusCodeName;

json Vec(const pb::Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

json MatrixJson(const pb::Transform& t) {
  json matrix = json::array();
  for (int r = 0; r < 4; ++r) {
    json row = json::array();
    for (int c = 0; c < 4; ++c)
      row.push_back(t.m_size() == 16 ? t.m(4 * r + c) : (r == c ? 1.0 : 0.0));
    matrix.push_back(row);
  }
  return matrix;
}

json AffordanceValueJson(const pb::AffordanceValue& a) {
  json value = {{"state", StateName(a.state())},
                {"source", SourceName(a.source())},
                {"confidence", a.confidence()}};
  if (a.has_computed_state()) {
    value["computed_state"] = StateName(a.computed_state());
    if (a.has_computed_confidence()) value["computed_confidence"] = a.computed_confidence();
  }
  if (a.has_predicted_state()) {
    value["predicted_state"] = StateName(a.predicted_state());
    value["predicted_confidence"] = a.predicted_confidence();
  }
  return value;
}

namespace {
const char* const kAffordanceNames[] = {"rollable", "containment",    "liquid-containment",
                                        "unstable", "stackable-onto", "sittable"};
}  // namespace

std::string AffordanceName(pb::Affordance a) {
  const int i = static_cast<int>(a) - 1;
  return i >= 0 && i < 6 ? kAffordanceNames[i] : "";
}

pb::Affordance AffordanceFromName(const std::string& name) {
  for (int i = 0; i < 6; ++i) {
    if (name == kAffordanceNames[i]) return static_cast<pb::Affordance>(i + 1);
  }
  return pb::AFFORDANCE_UNSPECIFIED;
}

std::string StateName(pb::AffordanceState s) {
  switch (s) {
    case pb::AVAILABLE:
      return "available";
    case pb::HIDDEN:
      return "hidden";
    case pb::ABSENT:
      return "absent";
    default:
      return "unspecified";
  }
}

std::string SourceName(pb::AffordanceSource s) {
  switch (s) {
    case pb::LABEL:
      return "label";
    case pb::PREDICTED:
      return "predicted";
    case pb::COMPUTED:
      return "computed";
    case pb::ESTIMATED:
      return "estimated";
    default:
      return "unspecified";
  }
}

std::string JobStateName(pb::JobState s) {
  switch (s) {
    case pb::QUEUED:
      return "queued";
    case pb::RUNNING:
      return "running";
    case pb::SUCCEEDED:
      return "succeeded";
    case pb::FAILED:
      return "failed";
    case pb::CANCELLED:
      return "cancelled";
    default:
      return "unspecified";
  }
}

json JobJson(const pb::Job& job) {
  return {{"id", job.id()},
          {"kind", job.kind()},
          {"state", JobStateName(job.state())},
          {"progress", job.progress()},
          {"message", job.message()},
          {"created_at", job.created_at()},
          {"started_at", job.started_at()},
          {"finished_at", job.finished_at()},
          {"classifier_version", job.classifier_version()},
          {"params",
           json::parse(job.params_json().empty() ? "{}" : job.params_json(), nullptr, false)}};
}

json SummaryJson(const pb::ModelSummary& s) {
  return {{"id", s.id()},
          {"name", s.name()},
          {"category", s.category()},
          {"vertex_count", s.vertex_count()},
          {"face_count", s.face_count()},
          {"stable_pose_count", s.stable_pose_count()},
          {"mesh_sha256", s.mesh_sha256()},
          {"created_at", s.created_at()},
          {"has_part_labels", s.has_part_labels()},
          {"recognition_views", s.recognition_views()}};
}

json PartCountsJson(const pb::Model& m) {
  json counts = json::object();
  for (const pb::PartLabelCount& c : m.part_labels()) counts[c.name()] = c.vertices();
  return counts;
}

json ModelJson(const pb::Model& m) {
  json j = SummaryJson(m.summary());
  j["mesh_format"] = m.mesh_format();
  j["mesh_bytes"] = m.mesh_bytes();
  j["scale_to_m"] = m.scale_to_m();
  j["up_axis"] = m.up_axis();
  j["mass"] = {{"watertight", m.mass().watertight()},
               {"volume_m3", m.mass().volume_m3()},
               {"hull_volume_m3", m.mass().hull_volume_m3()},
               {"surface_area_m2", m.mass().surface_area_m2()},
               {"center_of_mass", Vec(m.mass().center_of_mass())},
               {"center_of_mass_method", m.mass().center_of_mass_method()}};
  j["bbox_min"] = Vec(m.bbox_min());
  j["bbox_max"] = Vec(m.bbox_max());
  j["warnings"] = json::array();
  for (const std::string& w : m.warnings()) j["warnings"].push_back(w);
  j["stable_poses"] = json::array();
  for (const pb::StablePose& p : m.stable_poses()) {
    const json matrix = MatrixJson(p.table_from_model());
    json polygon = json::array();
    for (const pb::Vec3& v : p.support_polygon()) polygon.push_back(Vec(v));
    json affordances = json::object();
    for (const pb::AffordanceValue& a : p.affordances()) {
      affordances[AffordanceName(a.affordance())] = AffordanceValueJson(a);
    }
    j["stable_poses"].push_back({{"index", p.index()},
                                 {"up", Vec(p.up())},
                                 {"probability", p.probability()},
                                 {"tipping_angle_rad", p.tipping_angle_rad()},
                                 {"tipping_angle_deg", p.tipping_angle_rad() * 180.0 / M_PI},
                                 {"stability_margin_m", p.stability_margin_m()},
                                 {"com_height_m", p.com_height_m()},
                                 {"support_area_m2", p.support_area_m2()},
                                 {"table_from_model", matrix},
                                 {"support_polygon", polygon},
                                 {"affordances", affordances}});
    if (p.has_evidence()) {
      const pb::ComputedEvidence& e = p.evidence();
      j["stable_poses"].back()["evidence"] = {{"liquid_volume_m3", e.liquid_volume_m3()},
                                              {"liquid_depth_m", e.liquid_depth_m()},
                                              {"liquid_opening_m2", e.liquid_opening_m2()},
                                              {"contained_volume_m3", e.contained_volume_m3()},
                                              {"contained_depth_m", e.contained_depth_m()},
                                              {"rolling_height_change", e.rolling_height_change()},
                                              {"flat_top_diameter_m", e.flat_top_diameter_m()},
                                              {"flat_top_height_m", e.flat_top_height_m()},
                                              {"seat_diameter_m", e.seat_diameter_m()},
                                              {"seat_height_m", e.seat_height_m()},
                                              {"voxel_m", e.voxel_m()}};
    }
  }
  j["labels"] = json::object();
  for (const pb::StoredLabel& l : m.labels()) {
    json label = json::object();
    if (l.rules_size() > 0) {
      label["rules"] = json::array();
      for (const std::string& r : l.rules()) label["rules"].push_back(r);
      label["tolerance_deg"] = l.tolerance_deg();
      if (!l.up_axis().empty()) label["up_axis"] = l.up_axis();
    } else {
      label["per_pose"] = l.per_pose();
    }
    j["labels"][AffordanceName(l.affordance())] = label;
  }
  j["classifier_version"] = m.classifier_version();
  j["recognition_views"] = m.recognition_views();
  j["coloured_vertices"] = m.coloured_vertices();
  j["part_labels"] = PartCountsJson(m);
  return j;
}

json ErrorJson(const grpc::Status& status) {
  return {{"code", StatusCodeName(status.error_code())}, {"message", status.error_message()}};
}

// Prints a failed call and returns the exit code 1.
int Fail(const Cli& cli, const std::string& what, const grpc::Status& status) {
  std::cerr << kProgram << ": " << what << ": " << StatusCodeName(status.error_code()) << ": "
            << status.error_message() << "\n";
  if (cli.json_output) std::cout << json{{"error", ErrorJson(status)}}.dump(2) << "\n";
  return 1;
}

std::string ServerAddress(const Cli& cli) {
  const char* env_server = std::getenv("AFFORD_SERVER");
  return cli.args.Get(
      "server", env_server && *env_server ? env_server : afford::client::ClientOptions().server);
}

const char kConnectionUsage[] =
    "  --server defaults to $AFFORD_SERVER, else 127.0.0.1:50051.\n"
    "  --token-file FILE: the bearer token of a server started with --tokens (else\n"
    "  $AFFORD_TOKEN). --tls-ca FILE: talk TLS, trusting the CA that signed the server's\n"
    "  certificate; --tls-cert FILE --tls-key FILE: this client's certificate (mutual TLS).\n"
    "  --keepalive-s N: ping the server every N s, give the link up when a ping goes\n"
    "  unanswered N/2 s more (1-3600, default 30).\n";

bool ConnectionOptions(const Cli& cli, afford::client::ClientOptions& options, std::string& error) {
  options.server = ServerAddress(cli);
  if (cli.args.Has("token")) {
    error =
        "--token is not accepted: a token on the command line is visible to every user of this "
        "machine; put it in a file for --token-file FILE or in $AFFORD_TOKEN";
    return false;
  }
  if (cli.args.Has("token-file")) {
    std::string text;
    if (!ReadFile(cli.args.Get("token-file"), text, error)) return false;
    options.token = text.substr(0, text.find_first_of("\r\n"));
    if (options.token.empty()) {
      error = "the token file '" + cli.args.Get("token-file") + "' is empty";
      return false;
    }
  } else if (const char* env = std::getenv("AFFORD_TOKEN"); env && *env) {
    options.token = env;
  }
  const std::pair<const char*, std::string*> pem_files[] = {{"tls-ca", &options.tls_ca_pem},
                                                            {"tls-cert", &options.tls_cert_pem},
                                                            {"tls-key", &options.tls_key_pem}};
  for (const auto& [flag, pem] : pem_files) {
    if (cli.args.Has(flag) && !ReadFile(cli.args.Get(flag), *pem, error)) return false;
  }
  if (options.tls_cert_pem.empty() != options.tls_key_pem.empty()) {
    error = "--tls-cert and --tls-key go together";
    return false;
  }
  options.tls = cli.args.Has("tls-ca") || cli.args.Has("tls-cert");
  if (cli.args.Has("keepalive-s")) {
    int64_t keepalive_s = 0;
    if (!ParseInt64(cli.args.Get("keepalive-s"), keepalive_s) || keepalive_s < 1 ||
        keepalive_s > 3600) {
      error = "--keepalive-s must be a whole number of seconds from 1 to 3600, not '" +
              cli.args.Get("keepalive-s") + "'";
      return false;
    }
    options.keepalive_s = static_cast<int>(keepalive_s);
  }
  const std::string& host = options.server;
  const bool loopback = host.rfind("127.", 0) == 0 || host.rfind("localhost", 0) == 0 ||
                        host.rfind("[::1]", 0) == 0 || host.rfind("unix:", 0) == 0;
  if (!options.token.empty() && !options.tls && !loopback) {
    std::cerr << kProgram << ": warning: the token goes to " << host
              << " unencrypted; give --tls-ca FILE where the server serves TLS\n";
  }
  return true;
}

int Usage(const std::string& message) {
  std::cerr << kProgram << ": " << message << "\n\n" << kUsage << kConnectionUsage;
  return 2;
}

void PrintModelText(const pb::Model& m) {
  const pb::ModelSummary& s = m.summary();
  std::printf("%s  (id %lld, category %s)\n", s.name().c_str(), static_cast<long long>(s.id()),
              s.category().empty() ? "-" : s.category().c_str());
  std::printf("  mesh: %s, %lld bytes, %d vertices, %d faces, sha256 %.16s...\n",
              m.mesh_format().c_str(), static_cast<long long>(m.mesh_bytes()), s.vertex_count(),
              s.face_count(), s.mesh_sha256().c_str());
  std::printf("  scale_to_m %g, up %s, size %.3f x %.3f x %.3f m\n", m.scale_to_m(),
              m.up_axis().c_str(), m.bbox_max().x() - m.bbox_min().x(),
              m.bbox_max().y() - m.bbox_min().y(), m.bbox_max().z() - m.bbox_min().z());
  const pb::MassProperties& mass = m.mass();
  std::printf(
      "  watertight %s, volume %.4g m^3 (hull %.4g), centre of mass (%.4f, %.4f, %.4f) [%s]\n",
      mass.watertight() ? "yes" : "no", mass.volume_m3(), mass.hull_volume_m3(),
      mass.center_of_mass().x(), mass.center_of_mass().y(), mass.center_of_mass().z(),
      mass.center_of_mass_method().c_str());
  for (const std::string& w : m.warnings()) std::printf("  warning: %s\n", w.c_str());
  if (m.coloured_vertices() > 0) {
    std::printf("  colours: %d vertices, checked against frames' colour images\n",
                m.coloured_vertices());
  }
  if (m.part_labels_size() > 0) {
    std::printf("  part labels (vertices):");
    for (const pb::PartLabelCount& c : m.part_labels()) {
      if (c.vertices() > 0) std::printf(" %s %d", c.name().c_str(), c.vertices());
    }
    std::printf("\n");
  }
  std::printf("  stable poses: %d\n", m.stable_poses_size());
  std::printf("  %5s  %-26s  %11s  %12s  %10s  %12s\n", "index", "up (model frame)", "probability",
              "tipping_deg", "margin_m", "com_height_m");
  for (const pb::StablePose& p : m.stable_poses()) {
    std::printf("  %5d  (%7.4f, %7.4f, %7.4f)  %11.4f  %12.2f  %10.4f  %12.4f\n", p.index(),
                p.up().x(), p.up().y(), p.up().z(), p.probability(),
                p.tipping_angle_rad() * 180.0 / M_PI, p.stability_margin_m(), p.com_height_m());
  }
  for (const pb::StoredLabel& l : m.labels()) {
    std::string how;
    for (const std::string& r : l.rules()) how += (how.empty() ? "" : ",") + r;
    if (how.empty()) how = "per pose " + l.per_pose();
    std::printf("  label %-19s %s\n", AffordanceName(l.affordance()).c_str(), how.c_str());
  }
  if (m.stable_poses_size() > 0 && m.stable_poses(0).affordances_size() > 0) {
    std::printf(
        "  affordances per pose (A available, h hidden, - absent; source l label, p predicted,"
        " c computed; then each source's own answer: c: computed, p: predicted; classifier"
        " version %lld)\n",
        static_cast<long long>(m.classifier_version()));
    std::printf("  %5s", "index");
    for (int a = 1; a <= 6; ++a) {
      std::printf("  %-22s", AffordanceName(static_cast<pb::Affordance>(a)).c_str());
    }
    std::printf("\n");
    for (const pb::StablePose& p : m.stable_poses()) {
      std::printf("  %5d", p.index());
      for (const pb::AffordanceValue& a : p.affordances()) {
        const char state = a.state() == pb::AVAILABLE ? 'A' : a.state() == pb::HIDDEN ? 'h' : '-';
        const char source = a.source() == pb::LABEL ? 'l' : a.source() == pb::COMPUTED ? 'c' : 'p';
        auto letter = [](pb::AffordanceState s) {
          return s == pb::AVAILABLE ? 'A' : s == pb::HIDDEN ? 'h' : '-';
        };
        std::string cell(32, '\0');
        const int n =
            std::snprintf(cell.data(), cell.size(), "%c %c %.2f", state, source, a.confidence());
        cell.resize(static_cast<size_t>(std::max(0, n)));
        if (a.has_computed_state()) cell += std::string(" c:") + letter(a.computed_state());
        if (a.has_predicted_state()) cell += std::string(" p:") + letter(a.predicted_state());
        std::printf("  %-22s", cell.c_str());
      }
      std::printf("\n");
    }
  }
}

bool ReadFile(const fs::path& path, std::string& out, std::string& error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = "cannot read '" + path.string() + "'";
    return false;
  }
  std::ostringstream buffer;
  buffer << in.rdbuf();
  out = buffer.str();
  return true;
}

bool ParseInt64(const std::string& s, int64_t& out) {
  try {
    size_t used = 0;
    out = std::stoll(s, &used);
    return used == s.size();
  } catch (const std::exception&) {
    return false;
  }
}

bool ParseNumber(const Cli& cli, const std::string& name, std::optional<double>& out,
                 std::string& error) {
  if (!cli.args.Has(name)) return true;
  try {
    size_t used = 0;
    const std::string text = cli.args.Get(name);
    out = std::stod(text, &used);
    if (used != text.size() || !std::isfinite(*out)) throw std::invalid_argument(text);
  } catch (const std::exception&) {
    error = "--" + name + " needs a number; got '" + cli.args.Get(name) + "'";
    return false;
  }
  return true;
}

bool ReadPosedModels(const std::string& path,
                     google::protobuf::RepeatedPtrField<pb::PosedModel>* out, std::string& error) {
  std::string text;
  if (!ReadFile(path, text, error)) return false;
  try {
    const json j = json::parse(text);
    for (const json& o : j.at("objects")) {
      pb::PosedModel* posed = out->Add();
      posed->set_model(o.at("model").get<std::string>());
      const json& m = o.at("camera_from_object");
      if (m.size() != 4) throw std::runtime_error("camera_from_object needs 4 rows");
      for (const json& row : m) {
        if (row.size() != 4) throw std::runtime_error("camera_from_object rows need 4 numbers");
        for (const json& v : row) posed->mutable_camera_from_object()->add_m(v.get<double>());
      }
    }
  } catch (const std::exception& e) {
    error = "'" + path +
            "' is not a poses file ({\"objects\": [{\"model\", "
            "\"camera_from_object\": 4x4 rows}]}): " +
            e.what();
    return false;
  }
  return true;
}

bool WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return static_cast<bool>(out);
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string ExtensionOf(const fs::path& path) {
  std::string ext = Lower(path.extension().string());
  return ext.empty() ? "" : ext.substr(1);
}

}  // namespace afford::ctl
