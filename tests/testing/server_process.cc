#include "tests/testing/server_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

namespace afford::testing {
namespace {

std::vector<char*> CArgs(const std::vector<std::string>& argv) {
  std::vector<char*> c;
  for (const std::string& a : argv) c.push_back(const_cast<char*>(a.c_str()));
  c.push_back(nullptr);
  return c;
}

// Waits up to `wait` (scaled) for `pid` to exit, then kills it; its wait status.
int WaitOrKill(pid_t pid, std::chrono::seconds wait) {
  int status = 0;
  const auto deadline = DeadlineIn(wait);
  while (std::chrono::steady_clock::now() < deadline) {
    if (waitpid(pid, &status, WNOHANG) == pid) return status;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return status;
}

// The tools' own waits (deadlines, keepalive) are for a plain build: in a sanitizer build,
// `flag` with `plain` times the time scale (at most `most`) goes into `argv` unless the test
// gave `flag` itself in `given`.
void ScaleUnlessGiven(const std::vector<std::string>& given, const std::string& flag, int plain,
                      std::vector<std::string>& argv, int most = std::numeric_limits<int>::max()) {
  if (kTimeScale > 1 && std::find(given.begin(), given.end(), flag) == given.end())
    argv.insert(argv.end(), {flag, std::to_string(std::min(plain * kTimeScale, most))});
}

}  // namespace

std::string AffordctlPath() { return AFFORD_AFFORDCTL_PATH; }
std::string AffordPath() { return AFFORD_AFFORD_PATH; }
std::string AffordDPath() { return AFFORD_AFFORDD_PATH; }

std::string MakeTempDir(const std::string& prefix) {
  std::string pattern = (std::filesystem::temp_directory_path() / (prefix + "XXXXXX")).string();
  char* made = mkdtemp(pattern.data());
  return made ? std::string(made) : std::string();
}

CommandResult RunCommand(const std::vector<std::string>& argv, int timeout_s,
                         const std::string& stdin_text) {
  CommandResult result;
  int out_pipe[2], err_pipe[2];
  if (pipe(out_pipe) != 0 || pipe(err_pipe) != 0) return result;
  // Standard input from a file: no second writer loop, no pipe-buffer deadlock.
  std::string stdin_path = "/dev/null";
  if (!stdin_text.empty()) {
    stdin_path = MakeTempDir("afford_stdin_") + "/stdin.txt";
    std::ofstream(stdin_path, std::ios::binary) << stdin_text;
  }
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(out_pipe[1], STDOUT_FILENO);
    dup2(err_pipe[1], STDERR_FILENO);
    close(out_pipe[0]);
    close(err_pipe[0]);
    const int input = open(stdin_path.c_str(), O_RDONLY);
    dup2(input, STDIN_FILENO);
    std::vector<char*> args = CArgs(argv);
    execv(args[0], args.data());
    _exit(127);
  }
  close(out_pipe[1]);
  close(err_pipe[1]);
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  const auto deadline = DeadlineIn(std::chrono::seconds(timeout_s));
  int open_fds = 2;
  char buffer[65536];
  while (open_fds > 0 && std::chrono::steady_clock::now() < deadline) {
    if (poll(fds, 2, 200) <= 0) continue;
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP))) continue;
      const ssize_t n = read(fds[i].fd, buffer, sizeof buffer);
      if (n <= 0) {
        close(fds[i].fd);
        fds[i].fd = -1;
        --open_fds;
      } else {
        (i == 0 ? result.out : result.err).append(buffer, n);
      }
    }
  }
  if (open_fds > 0) kill(pid, SIGKILL);
  for (auto& fd : fds)
    if (fd.fd >= 0) close(fd.fd);
  int status = 0;
  waitpid(pid, &status, 0);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  if (!stdin_text.empty())
    std::filesystem::remove_all(std::filesystem::path(stdin_path).parent_path());
  return result;
}

ServerProcess::ServerProcess(std::string db_path, std::vector<std::string> extra_flags)
    : db_path_(std::move(db_path)), extra_flags_(std::move(extra_flags)) {
  if (db_path_.empty()) {
    db_path_ = MakeTempDir("affordd_test_") + "/models.db";
    owns_db_ = true;
  }
}

ServerProcess::~ServerProcess() {
  Stop();
  if (owns_db_) std::filesystem::remove_all(std::filesystem::path(db_path_).parent_path());
  if (!log_path_.empty()) std::filesystem::remove(log_path_);
  if (!out_path_.empty()) std::filesystem::remove(out_path_);
}

bool ServerProcess::Start() {
  log_path_ = db_path_ + ".log";
  out_path_ = db_path_ + ".out";
  std::vector<std::string> argv = {AffordDPath(), "--listen", "127.0.0.1:0", "--db", db_path_};
  argv.insert(argv.end(), extra_flags_.begin(), extra_flags_.end());
  // The server drops a connection whose ping it sees answered 10 s late; a sanitizer build
  // under load is that slow (a real frame's call was reset under TSan). A test of keepalive
  // sets its own.
  ScaleUnlessGiven(extra_flags_, "--keepalive-s", 20, argv);
  // Emptied first: an earlier server on the same database wrote its own address there.
  std::ofstream(out_path_, std::ios::trunc).close();
  pid_ = fork();
  if (pid_ == 0) {
    // Files, not pipes: the server may write more lines after the test has read the first.
    const int out = open(out_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(out, STDOUT_FILENO);
    const int log = open(log_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(log, STDERR_FILENO);
    std::vector<char*> args = CArgs(argv);
    execv(args[0], args.data());
    _exit(127);
  }
  // The first line is "affordd listening on HOST:PORT".
  const auto deadline = DeadlineIn(std::chrono::seconds(30));
  std::vector<std::string> lines;
  while ((lines = StdoutLines()).empty() && std::chrono::steady_clock::now() < deadline) {
    if (waitpid(pid_, nullptr, WNOHANG) == pid_) {
      pid_ = -1;
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (lines.empty()) return false;
  address_ = lines[0].substr(lines[0].rfind(' ') + 1);
  return lines[0].rfind("affordd listening on ", 0) == 0;
}

std::vector<std::string> ServerProcess::StdoutLines() const {
  std::ifstream in(out_path_);
  std::vector<std::string> lines;
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  size_t start = 0;
  for (size_t nl; (nl = text.find('\n', start)) != std::string::npos; start = nl + 1) {
    lines.push_back(text.substr(start, nl - start));
  }
  return lines;
}

std::string ServerProcess::StderrText() const {
  std::ifstream in(log_path_);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void ServerProcess::Stop() {
  if (pid_ <= 0) return;
  kill(pid_, SIGTERM);
  WaitOrKill(pid_, std::chrono::seconds(10));
  pid_ = -1;
}

int ServerProcess::Terminate() {
  if (pid_ <= 0) return -1;
  kill(pid_, SIGTERM);
  const int status = WaitOrKill(pid_, std::chrono::seconds(60));
  pid_ = -1;
  return status;
}

void ServerProcess::Kill() {
  if (pid_ <= 0) return;
  kill(pid_, SIGKILL);
  int status = 0;
  waitpid(pid_, &status, 0);
  pid_ = -1;
}

// The CLIs' own waits: affordctl's deadline for a call (600 s), afford's for a frame (60 s),
// and both CLIs' keepalive (a link given up when a ping goes unanswered 15 s), which a
// sanitizer build of the server under load outlasts.
CommandResult ServerProcess::Ctl(const std::vector<std::string>& args, int timeout_s,
                                 const std::string& stdin_text) const {
  std::vector<std::string> argv = {AffordctlPath(), "--server", address_};
  ScaleUnlessGiven(args, "--deadline-s", 600, argv);
  ScaleUnlessGiven(args, "--keepalive-s", 30, argv, 3600);
  argv.insert(argv.end(), args.begin(), args.end());
  return RunCommand(argv, timeout_s, stdin_text);
}

CommandResult ServerProcess::Afford(const std::vector<std::string>& args, int timeout_s) const {
  std::vector<std::string> argv = {AffordPath(), "--server", address_};
  ScaleUnlessGiven(args, "--keepalive-s", 30, argv, 3600);
  argv.insert(argv.end(), args.begin(), args.end());
  const bool frames = std::find(args.begin(), args.end(), "recognize") != args.end() ||
                      std::find(args.begin(), args.end(), "stream") != args.end();
  if (frames) ScaleUnlessGiven(args, "--deadline-ms", 60000, argv);
  return RunCommand(argv, timeout_s);
}

std::string WaitForViewsState(const ServerProcess& server, const std::string& model,
                              const std::string& state, std::chrono::seconds wait) {
  const auto deadline = DeadlineIn(wait);
  std::string seen;
  while (true) {
    const CommandResult shown = server.Ctl({"--json", "model", "show", model});
    const nlohmann::json answer = nlohmann::json::parse(shown.out, nullptr, false);
    if (answer.is_object() && answer.contains("recognition_views"))
      seen = answer["recognition_views"].get<std::string>();
    if (seen.rfind(state, 0) == 0 || std::chrono::steady_clock::now() >= deadline) return seen;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
}

}  // namespace afford::testing
