#include "service/isolated_analysis.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <new>
#include <sstream>
#include <thread>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/base/sanitizers.h"
#include "core/base/status_macros.h"

namespace afford {
namespace {

namespace fs = std::filesystem;

constexpr char kRecordName[] = "upload";
constexpr char kMeshMagic[8] = {'A', 'F', 'M', 'E', 'S', 'H', '1', '\0'};

bool WriteFile(const fs::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return static_cast<bool>(out);
}

absl::StatusOr<std::string> ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::InternalError(absl::StrCat("cannot read ", path.filename().string()));
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// The options as "key=value" lines.
std::string EncodeOptions(const UploadAnalysisOptions& o) {
  const EvidenceOptions& e = o.evidence;
  std::string text;
  auto add = [&](const char* key, const auto& value) {
    absl::StrAppend(&text, key, "=", value, "\n");
  };
  auto add_real = [&](const char* key, double value) {
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, "%.17g", value);
    add(key, buffer);
  };
  add("format", o.format);
  add_real("scale_to_m", o.scale_to_m);
  add("max_faces", o.max_faces);
  add("max_vertices", o.max_vertices);
  add("parts_kind", static_cast<int>(o.part_labels.kind));
  add("ply_property", o.part_labels.ply_property);
  add("colour_tolerance", o.part_labels.colour_tolerance);
  add("voxels_along_longest", e.voxels_along_longest);
  add_real("small_object_diameter_m", e.small_object_diameter_m);
  add_real("min_liquid_depth_m", e.min_liquid_depth_m);
  add_real("level_tolerance_deg", e.level_tolerance_deg);
  add_real("min_stack_diameter_m", e.min_stack_diameter_m);
  add_real("min_seat_diameter_m", e.min_seat_diameter_m);
  add_real("seat_height_min_m", e.seat_height_min_m);
  add_real("seat_height_max_m", e.seat_height_max_m);
  add_real("rolling_turn_deg", e.rolling_turn_deg);
  add_real("max_rolling_change", e.max_rolling_change);
  return text;
}

absl::StatusOr<UploadAnalysisOptions> DecodeOptions(const std::string& text,
                                                    std::string label_file) {
  std::map<std::string, std::string> values;
  for (absl::string_view line : absl::StrSplit(text, '\n', absl::SkipEmpty())) {
    const size_t eq = line.find('=');
    if (eq != absl::string_view::npos) {
      values[std::string(line.substr(0, eq))] = std::string(line.substr(eq + 1));
    }
  }
  bool ok = true;
  auto real = [&](const char* key, double& out) { ok &= absl::SimpleAtod(values[key], &out); };
  auto integer = [&](const char* key, auto& out) { ok &= absl::SimpleAtoi(values[key], &out); };
  UploadAnalysisOptions o;
  o.format = values["format"];
  real("scale_to_m", o.scale_to_m);
  integer("max_faces", o.max_faces);
  integer("max_vertices", o.max_vertices);
  int kind = 0;
  integer("parts_kind", kind);
  o.part_labels.kind = static_cast<PartLabelSource::Kind>(kind);
  o.part_labels.ply_property = values["ply_property"];
  integer("colour_tolerance", o.part_labels.colour_tolerance);
  o.part_labels.label_file = std::move(label_file);
  EvidenceOptions& e = o.evidence;
  integer("voxels_along_longest", e.voxels_along_longest);
  real("small_object_diameter_m", e.small_object_diameter_m);
  real("min_liquid_depth_m", e.min_liquid_depth_m);
  real("level_tolerance_deg", e.level_tolerance_deg);
  real("min_stack_diameter_m", e.min_stack_diameter_m);
  real("min_seat_diameter_m", e.min_seat_diameter_m);
  real("seat_height_min_m", e.seat_height_min_m);
  real("seat_height_max_m", e.seat_height_max_m);
  real("rolling_turn_deg", e.rolling_turn_deg);
  real("max_rolling_change", e.max_rolling_change);
  if (!ok || kind < 0 || kind > static_cast<int>(PartLabelSource::Kind::kLabelFile)) {
    return absl::InternalError("the analysis request is malformed");
  }
  return o;
}

// Vertex and face counts, then the vertices (3 doubles each) and faces (3 int32 each).
std::string EncodeMesh(const TriangleMesh& mesh) {
  const uint64_t counts[2] = {mesh.vertices.size(), mesh.faces.size()};
  std::string bytes(kMeshMagic, sizeof kMeshMagic);
  bytes.append(reinterpret_cast<const char*>(counts), sizeof counts);
  for (const Eigen::Vector3d& v : mesh.vertices) {
    bytes.append(reinterpret_cast<const char*>(v.data()), 3 * sizeof(double));
  }
  for (const Eigen::Vector3i& f : mesh.faces) {
    const int32_t ids[3] = {f.x(), f.y(), f.z()};
    bytes.append(reinterpret_cast<const char*>(ids), sizeof ids);
  }
  return bytes;
}

absl::StatusOr<TriangleMesh> DecodeMesh(const std::string& bytes) {
  const absl::Status bad = absl::InternalError("the analysed mesh came back malformed");
  uint64_t counts[2] = {0, 0};
  const size_t header = sizeof kMeshMagic + sizeof counts;
  if (bytes.size() < header || std::memcmp(bytes.data(), kMeshMagic, sizeof kMeshMagic) != 0) {
    return bad;
  }
  std::memcpy(counts, bytes.data() + sizeof kMeshMagic, sizeof counts);
  constexpr uint64_t kMaxCount = uint64_t{1} << 31;
  if (counts[0] >= kMaxCount || counts[1] >= kMaxCount ||
      bytes.size() != header + counts[0] * 3 * sizeof(double) + counts[1] * 3 * sizeof(int32_t)) {
    return bad;
  }
  TriangleMesh mesh;
  mesh.vertices.resize(counts[0]);
  mesh.faces.resize(counts[1]);
  const char* p = bytes.data() + header;
  for (Eigen::Vector3d& v : mesh.vertices) {
    std::memcpy(v.data(), p, 3 * sizeof(double));
    p += 3 * sizeof(double);
  }
  for (Eigen::Vector3i& f : mesh.faces) {
    int32_t ids[3];
    std::memcpy(ids, p, sizeof ids);
    p += sizeof ids;
    for (int k = 0; k < 3; ++k) {
      if (ids[k] < 0 || static_cast<uint64_t>(ids[k]) >= counts[0]) return bad;
    }
    f = Eigen::Vector3i(ids[0], ids[1], ids[2]);
  }
  return mesh;
}

void WriteStatus(const fs::path& dir, const absl::Status& status) {
  WriteFile(dir / "status", absl::StrCat(static_cast<int>(status.code()), "\n", status.message()));
}

// The status the child wrote; INTERNAL when there is none.
absl::Status ReadStatus(const fs::path& dir) {
  absl::StatusOr<std::string> text = ReadFile(dir / "status");
  if (!text.ok()) return absl::InternalError("the mesh analysis ended without an answer");
  const size_t newline = text->find('\n');
  int code = 0;
  if (newline == std::string::npos || !absl::SimpleAtoi(text->substr(0, newline), &code) ||
      code < 0 || code > 16) {
    return absl::InternalError("the mesh analysis gave a malformed answer");
  }
  return absl::Status(static_cast<absl::StatusCode>(code), text->substr(newline + 1));
}

// A private temporary folder, removed with this object.
class WorkDir {
 public:
  explicit WorkDir(const std::string& parent) {
    std::string pattern = (fs::path(parent.empty() ? fs::temp_directory_path().string() : parent) /
                           "affordd-analysis-XXXXXX")
                              .string();
    if (mkdtemp(pattern.data()) != nullptr) path_ = pattern;
  }
  ~WorkDir() {
    std::error_code ec;
    if (!path_.empty()) fs::remove_all(path_, ec);
  }
  WorkDir(const WorkDir&) = delete;
  WorkDir& operator=(const WorkDir&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// The answer of a child that ran out of memory.
absl::Status OutOfMemory() {
  rlimit limit{};
  getrlimit(RLIMIT_AS, &limit);
  return absl::ResourceExhaustedError(
      absl::StrCat("analysing the mesh needs more memory than the limit of ", limit.rlim_cur >> 20,
                   " MB (affordd --analysis-memory-mb); simplify the mesh or raise the limit"));
}

// True when this process's peak address space came within a tenth of its limit: a library
// that failed then (qhull, assimp) failed for memory, whatever its message says.
bool NearMemoryLimit() {
  rlimit limit{};
  if (getrlimit(RLIMIT_AS, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) return false;
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmPeak:", 0) == 0) {
      const double peak_bytes = std::atof(line.c_str() + 7) * 1024;
      return peak_bytes > 0.9 * static_cast<double>(limit.rlim_cur);
    }
  }
  return false;
}

absl::StatusOr<UploadAnalysis> AnalyseInChild(const IsolationOptions& isolation,
                                              std::string_view mesh_bytes,
                                              const UploadAnalysisOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  WorkDir work(isolation.temp_dir);
  if (work.path().empty()) {
    return absl::InternalError("cannot make a temporary folder for the mesh analysis");
  }
  if (!WriteFile(work.path() / "mesh", mesh_bytes) ||
      !WriteFile(work.path() / "request", EncodeOptions(options)) ||
      !WriteFile(work.path() / "labels", options.part_labels.label_file)) {
    return absl::ResourceExhaustedError(
        "cannot write the upload to the temporary folder for its analysis (disk full?)");
  }

  // Everything the child needs is made before fork: after it, only system calls.
  const std::string work_dir = work.path().string();
  const std::string log_path = (work.path() / "log").string();
  std::vector<char*> argv = {const_cast<char*>(isolation.helper_path.c_str()),
                             const_cast<char*>(work_dir.c_str()), nullptr};
  const int log = open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  const rlim_t memory = static_cast<rlim_t>(isolation.memory_mb) << 20;
  const rlim_t cpu = static_cast<rlim_t>(isolation.timeout_s) + 5;
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) {
    if (log >= 0) close(log);
    return absl::InternalError(
        absl::StrCat("cannot start the mesh analysis: ", std::strerror(errno)));
  }
  if (pid == 0) {
    if (log >= 0) {
      dup2(log, STDOUT_FILENO);
      dup2(log, STDERR_FILENO);
    }
    close_range(3, ~0U, 0);  // not the server's sockets or database
    const rlimit as_limit{memory, memory}, cpu_limit{cpu, cpu + 5}, no_core{0, 0};
    if (!kUnderShadowMemorySanitizer) setrlimit(RLIMIT_AS, &as_limit);
    setrlimit(RLIMIT_CPU, &cpu_limit);
    setrlimit(RLIMIT_CORE, &no_core);
    prctl(PR_SET_PDEATHSIG, SIGKILL);  // dies with the server
    if (getppid() != parent) _exit(127);
    execv(argv[0], argv.data());
    _exit(127);
  }
  if (log >= 0) close(log);

  const auto deadline = start + std::chrono::seconds(isolation.timeout_s);
  int wait_status = 0;
  bool timed_out = false;
  while (true) {
    const pid_t done = waitpid(pid, &wait_status, WNOHANG);
    if (done == pid || (done < 0 && errno != EINTR)) break;
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &wait_status, 0);
      timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (timed_out || (WIFSIGNALED(wait_status) && WTERMSIG(wait_status) == SIGXCPU)) {
    return absl::ResourceExhaustedError(
        absl::StrCat("analysing the mesh took longer than the limit of ", isolation.timeout_s,
                     " s (affordd --analysis-timeout-s); simplify the mesh or raise the limit"));
  }
  if (WIFSIGNALED(wait_status)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the mesh importer crashed on this file (signal ", WTERMSIG(wait_status), ", ",
        strsignal(WTERMSIG(wait_status)),
        "); it is malformed or too large for the analysis memory limit of ", isolation.memory_mb,
        " MB (affordd --analysis-memory-mb). The server is unaffected"));
  }
  if (WIFEXITED(wait_status) && WEXITSTATUS(wait_status) == 127) {
    return absl::InternalError(
        absl::StrCat("cannot run the mesh analysis helper '", isolation.helper_path, "'"));
  }
  RETURN_IF_ERROR(ReadStatus(work.path()));

  ASSIGN_OR_RETURN(const std::unique_ptr<storage::ModelStore> store,
                   storage::OpenSqliteModelStore((work.path() / "analysis.db").string()));
  UploadAnalysis result;
  ASSIGN_OR_RETURN(result.record, store->GetModel(kRecordName, /*with_mesh=*/false));
  result.record.id = 0;
  ASSIGN_OR_RETURN(const std::string mesh, ReadFile(work.path() / "mesh.bin"));
  ASSIGN_OR_RETURN(result.mesh, DecodeMesh(mesh));
  ASSIGN_OR_RETURN(const std::string timing, ReadFile(work.path() / "timing"));
  std::vector<std::string> times = absl::StrSplit(timing, ' ');
  if (times.size() != 2 || !absl::SimpleAtod(times[0], &result.analysis_ms) ||
      !absl::SimpleAtod(times[1], &result.evidence_ms)) {
    return absl::InternalError("the mesh analysis gave a malformed timing");
  }
  const double total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  result.isolation_ms = std::max(0.0, total_ms - result.analysis_ms - result.evidence_ms);
  return result;
}

}  // namespace

absl::Status ValidateIsolationOptions(const IsolationOptions& options) {
  if (options.memory_mb < 256 || options.memory_mb > (1 << 20)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the analysis memory limit is ", options.memory_mb, " MB; it must be 256 to 1048576"));
  }
  if (options.timeout_s < 1 || options.timeout_s > 86400) {
    return absl::InvalidArgumentError(absl::StrCat("the analysis time limit is ", options.timeout_s,
                                                   " s; it must be 1 to 86400"));
  }
  if (access(options.helper_path.c_str(), X_OK) != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("the mesh analysis helper '", options.helper_path,
                     "' is not an executable (it is installed next to affordd)"));
  }
  return absl::OkStatus();
}

UploadAnalyser IsolatedAnalyser(IsolationOptions options) {
  return [options = std::move(options)](std::string_view mesh_bytes,
                                        const UploadAnalysisOptions& upload) {
    return AnalyseInChild(options, mesh_bytes, upload);
  };
}

int RunAnalysisChild(const std::string& work_dir) {
  const fs::path dir(work_dir);
  try {
    absl::StatusOr<std::string> request = ReadFile(dir / "request");
    absl::StatusOr<std::string> labels = ReadFile(dir / "labels");
    absl::StatusOr<std::string> mesh = ReadFile(dir / "mesh");
    if (!request.ok() || !labels.ok() || !mesh.ok()) {
      WriteStatus(dir, absl::InternalError("the analysis request is incomplete"));
      return 1;
    }
    absl::StatusOr<UploadAnalysisOptions> options = DecodeOptions(*request, *labels);
    if (!options.ok()) {
      WriteStatus(dir, options.status());
      return 1;
    }
    absl::StatusOr<UploadAnalysis> analysis = AnalyseUpload(*mesh, *options);
    if (!analysis.ok()) {
      WriteStatus(dir, NearMemoryLimit() ? OutOfMemory() : analysis.status());
      return 1;
    }
    storage::SqliteOptions sqlite;
    sqlite.synchronous_full = false;
    absl::StatusOr<std::unique_ptr<storage::ModelStore>> store =
        storage::OpenSqliteModelStore((dir / "analysis.db").string(), sqlite);
    analysis->record.name = kRecordName;
    absl::Status stored =
        store.ok() ? (*store)->AddModel(analysis->record).status() : store.status();
    if (!stored.ok() || !WriteFile(dir / "mesh.bin", EncodeMesh(analysis->mesh)) ||
        !WriteFile(dir / "timing",
                   absl::StrCat(analysis->analysis_ms, " ", analysis->evidence_ms))) {
      WriteStatus(
          dir, absl::InternalError(absl::StrCat("cannot write the analysis: ", stored.message())));
      return 1;
    }
    WriteStatus(dir, absl::OkStatus());
    return 0;
  } catch (const std::bad_alloc&) {
    WriteStatus(dir, OutOfMemory());
    return 1;
  }
}

std::string ExecutableDir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? "." : exe.parent_path().string();
}

}  // namespace afford
