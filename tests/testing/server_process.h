#pragma once
// Starts the real affordd binary on 127.0.0.1:0 with a temporary database, and runs the real
// affordctl against it. Used by the integration and real-data suites. Every time limit here is
// for a plain build and is multiplied by the build's time scale (time_scale.h).

#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

#include "tests/testing/time_scale.h"

namespace afford::testing {

struct CommandResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs `argv` (no shell), with a time limit, and captures its output. `stdin_text` is what the
// command reads on standard input (empty: /dev/null).
CommandResult RunCommand(const std::vector<std::string>& argv, int timeout_s = 300,
                         const std::string& stdin_text = "");

class ServerProcess {
 public:
  // `db_path` empty: a fresh temporary file. `extra_flags` go after --listen and --db.
  explicit ServerProcess(std::string db_path = "", std::vector<std::string> extra_flags = {});
  ~ServerProcess();
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  bool Start();  // false when the server did not print its address within 30 s
  void Stop();   // SIGTERM, then wait
  void Kill();   // SIGKILL: a crash, for recovery tests
  // SIGTERM, and the wait status once it has exited (within 60 s; then it is killed).
  int Terminate();
  const std::string& address() const { return address_; }
  const std::string& db_path() const { return db_path_; }
  pid_t pid() const { return pid_; }
  // Its standard output so far, by complete lines (the first: "affordd listening on ...").
  std::vector<std::string> StdoutLines() const;
  // Its standard error (the log) so far.
  std::string StderrText() const;

  // affordctl --server ADDRESS args...
  CommandResult Ctl(const std::vector<std::string>& args, int timeout_s = 300,
                    const std::string& stdin_text = "") const;
  // afford (the robot CLI) --server ADDRESS args...
  CommandResult Afford(const std::vector<std::string>& args, int timeout_s = 300) const;

 private:
  std::string db_path_;
  bool owns_db_ = false;
  std::vector<std::string> extra_flags_;
  pid_t pid_ = -1;
  std::string address_;
  std::string log_path_;
  std::string out_path_;
};

std::string AffordctlPath();
std::string AffordDPath();
std::string AffordPath();
// A new empty temporary directory.
std::string MakeTempDir(const std::string& prefix);

// Polls `affordctl model show MODEL` until the state of its recognition views starts with
// `state` ("ready", "failed") or `wait` (scaled) has passed; the last state seen.
std::string WaitForViewsState(const ServerProcess& server, const std::string& model,
                              const std::string& state, std::chrono::seconds wait);

}  // namespace afford::testing
