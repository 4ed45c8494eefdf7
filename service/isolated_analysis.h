#pragma once
// Parsing and measuring an uploaded mesh in a child process, so that an importer crash, hang or
// memory blow-up on a hostile file costs the child, not the server. The child (the
// `affordd-analyse` helper, a few lines around RunAnalysisChild) runs AnalyseUpload under an
// address-space limit (RLIMIT_AS) and a CPU limit, and is killed when its wall-clock time is
// up. Files in a private temporary folder carry the request and the answer: the upload, the
// options, and the analysis as one model record in a SQLite file (the store's own format) with
// the imported mesh beside it.

#include <string>

#include "service/registration.h"

namespace afford {

struct IsolationOptions {
  std::string helper_path;   // the affordd-analyse executable
  int64_t memory_mb = 4096;  // the child's address-space limit
  int timeout_s = 300;       // wall-clock limit; the CPU limit is a little longer
  std::string temp_dir;      // empty: the system's temporary folder
};

// INVALID_ARGUMENT naming the option out of range, or a helper that is not an executable.
absl::Status ValidateIsolationOptions(const IsolationOptions& options);

// An analyser for RegistrationLimits::analyser. Its answers are AnalyseUpload's, and in
// addition: RESOURCE_EXHAUSTED when the child ran out of time or memory, INVALID_ARGUMENT when
// the importer crashed on the file (naming the signal), INTERNAL when the child could not be
// started or gave no answer.
UploadAnalyser IsolatedAnalyser(IsolationOptions options);

// The helper's main: analyses WORK_DIR/mesh with WORK_DIR/request and writes WORK_DIR/status
// (and on success WORK_DIR/analysis.db and WORK_DIR/mesh.bin). Returns the exit code.
int RunAnalysisChild(const std::string& work_dir);

// The folder of the running executable (to find the helper next to affordd).
std::string ExecutableDir();

}  // namespace afford
