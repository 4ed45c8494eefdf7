// Uploaded meshes are parsed and measured in a child process: a crash, a time or memory blow-up
// there is a clear answer to that upload and the server goes on serving.

#include <dirent.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "core/base/sanitizers.h"
#include "core/geometry/mesh_io.h"
#include "core/geometry/primitives.h"
#include "tests/testing/server_process.h"
#include "tests/testing/time_scale.h"

namespace afford::testing {
namespace {

using ::testing::HasSubstr;

// A 0.1 m sphere of 1.3 million triangles: seconds of analysis and hundreds of MB.
std::string WriteFineSphere(const std::string& dir) {
  const std::string path = dir + "/fine_sphere.ply";
  const std::string bytes = WritePlyBinary(MakeIcosphere(0.1, 8));
  std::ofstream(path, std::ios::binary).write(bytes.data(), bytes.size());
  return path;
}

std::string WriteBox(const std::string& dir) {
  const std::string path = dir + "/box.ply";
  const std::string bytes = WritePlyBinary(MakeBox({0, 0, 0}, {0.1, 0.06, 0.04}));
  std::ofstream(path, std::ios::binary).write(bytes.data(), bytes.size());
  return path;
}

// The server goes on: it lists and registers after the refused upload.
void ExpectServing(const ServerProcess& server, const std::string& dir) {
  const CommandResult added = server.Ctl({"model", "add", WriteBox(dir)});
  EXPECT_EQ(added.exit_code, 0) << added.err;
  const CommandResult listed = server.Ctl({"model", "list"});
  EXPECT_EQ(listed.exit_code, 0) << listed.err;
  EXPECT_THAT(listed.out, HasSubstr("box"));
  EXPECT_THAT(listed.out, ::testing::Not(HasSubstr("fine_sphere")));
}

TEST(IsolatedAnalysisCli, AnAnalysisBeyondItsTimeLimitIsRefused) {
  const std::string dir = MakeTempDir("isolation_time");
  // A second, in a plain build: the box takes a fraction of it, the sphere seconds.
  const std::string limit = std::to_string(kTimeScale);
  ServerProcess server("", {"--no-demo-models", "--analysis-timeout-s", limit});
  ASSERT_TRUE(server.Start());
  const CommandResult slow = server.Ctl({"model", "add", WriteFineSphere(dir)});
  EXPECT_EQ(slow.exit_code, 1);
  EXPECT_THAT(slow.err, HasSubstr("RESOURCE_EXHAUSTED: analysing the mesh took longer than the "
                                  "limit of " +
                                  limit + " s (affordd --analysis-timeout-s)"));
  ExpectServing(server, dir);
}

TEST(IsolatedAnalysisCli, AnAnalysisBeyondItsMemoryLimitIsRefused) {
  if (kUnderShadowMemorySanitizer) {
    GTEST_SKIP() << "skipped on purpose: a sanitizer's shadow memory leaves no room for an "
                    "address-space limit; "
                    "the uninstrumented suite checks it";
  }
  const std::string dir = MakeTempDir("isolation_memory");
  ServerProcess server("", {"--no-demo-models", "--analysis-memory-mb", "256"});
  ASSERT_TRUE(server.Start());
  const CommandResult big = server.Ctl({"model", "add", WriteFineSphere(dir)});
  EXPECT_EQ(big.exit_code, 1);
  EXPECT_THAT(big.err, HasSubstr("RESOURCE_EXHAUSTED: analysing the mesh needs more memory than "
                                 "the limit of 256 MB (affordd --analysis-memory-mb)"));
  ExpectServing(server, dir);
}

TEST(IsolatedAnalysisCli, FaceAndVertexLimitsAreTheServersSettings) {
  const std::string dir = MakeTempDir("isolation_counts");
  ServerProcess server("", {"--no-demo-models", "--max-faces", "10", "--max-vertices", "100"});
  ASSERT_TRUE(server.Start());
  const CommandResult box = server.Ctl({"model", "add", WriteBox(dir)});
  EXPECT_EQ(box.exit_code, 1);
  EXPECT_THAT(box.err, HasSubstr("INVALID_ARGUMENT: mesh has 8 vertices and 12 faces; at most 100 "
                                 "vertices and 10 faces are accepted"));
  const CommandResult bad_flag = RunCommand(
      {AffordDPath(), "--listen", "127.0.0.1:0", "--db", dir + "/m.db", "--max-faces", "2"}, 30);
  EXPECT_EQ(bad_flag.exit_code, 2);
  EXPECT_THAT(bad_flag.err, HasSubstr("'max_faces' must be at least 4"));
}

// The pids of the server's analysis children.
std::vector<pid_t> AnalysisChildren(pid_t server) {
  std::vector<pid_t> children;
  DIR* proc = opendir("/proc");
  while (dirent* entry = proc ? readdir(proc) : nullptr) {
    const pid_t pid = static_cast<pid_t>(std::atoi(entry->d_name));
    if (pid <= 0) continue;
    std::ifstream status("/proc/" + std::string(entry->d_name) + "/status");
    std::string line, name;
    pid_t parent = 0;
    while (std::getline(status, line)) {
      if (line.rfind("Name:", 0) == 0) name = line.substr(line.find_first_not_of(" \t", 5));
      if (line.rfind("PPid:", 0) == 0) parent = static_cast<pid_t>(std::atoi(line.c_str() + 5));
    }
    if (parent == server && name.rfind("affordd-analyse", 0) == 0) children.push_back(pid);
  }
  if (proc) closedir(proc);
  return children;
}

TEST(IsolatedAnalysisCli, AnImporterCrashCostsTheChildNotTheServer) {
  const std::string dir = MakeTempDir("isolation_crash");
  ServerProcess server("", {"--no-demo-models"});
  ASSERT_TRUE(server.Start());
  const std::string sphere = WriteFineSphere(dir);
  CommandResult upload;
  std::thread uploader([&] { upload = server.Ctl({"model", "add", sphere}); });
  // The child stands for the importer: it dies of a segmentation fault while it works.
  bool crashed = false;
  const auto give_up = DeadlineIn(std::chrono::seconds(10));
  while (!crashed && std::chrono::steady_clock::now() < give_up) {
    for (pid_t child : AnalysisChildren(server.pid())) crashed |= kill(child, SIGSEGV) == 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  uploader.join();
  ASSERT_TRUE(crashed) << "no analysis child was seen";
  EXPECT_EQ(upload.exit_code, 1);
  EXPECT_THAT(upload.err, HasSubstr("INVALID_ARGUMENT: the mesh importer crashed on this file "
                                    "(signal 11, Segmentation fault)"));
  EXPECT_THAT(upload.err, HasSubstr("The server is unaffected"));
  ExpectServing(server, dir);
}

}  // namespace
}  // namespace afford::testing
