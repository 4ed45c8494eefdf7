// Access control through the real server: bearer tokens and roles on every RPC, TLS and mutual
// TLS with certificates made here by openssl, and the refusal to listen beyond loopback without
// credentials.

#include <gmock/gmock.h>
#include <google/protobuf/descriptor.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>

#include "affordance/v1/affordance.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "tests/testing/server_process.h"
#include "tests/testing/time_scale.h"

namespace afford::testing {
namespace {

using ::testing::HasSubstr;

constexpr char kAdminToken[] = "admin-token-7f3a";
constexpr char kRobotToken[] = "robot-token-91c2";
// SHA-256 of the two tokens (printf %s TOKEN | sha256sum).
std::string TokensFile(const std::string& dir) {
  const std::string path = dir + "/tokens";
  const CommandResult admin = RunCommand(
      {"/usr/bin/env", "sh", "-c", std::string("printf %s ") + kAdminToken + " | sha256sum"});
  const CommandResult robot = RunCommand(
      {"/usr/bin/env", "sh", "-c", std::string("printf %s ") + kRobotToken + " | sha256sum"});
  std::ofstream(path) << "# test tokens\nadmin " << admin.out.substr(0, 64) << "\nrobot "
                      << robot.out.substr(0, 64) << "  # the arm\n";
  return path;
}

// The RPCs that change models or classifiers; every other RPC is open to robots.
const std::set<std::string> kAdminMethods = {"AddModel", "DeleteModel", "LabelModel",
                                             "Retrain",  "CancelJob",   "RollbackClassifiers"};

// Calls `method` with one empty request message (none for client-streaming methods), reads
// every answer and returns the call's status.
grpc::Status CallWithEmptyRequest(const std::shared_ptr<grpc::Channel>& channel,
                                  const google::protobuf::MethodDescriptor& method,
                                  const std::string& token) {
  grpc::GenericStub stub(channel);
  grpc::CompletionQueue queue;
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + Scaled(std::chrono::seconds(30)));
  if (!token.empty()) context.AddMetadata("authorization", std::string("Bearer ") + token);
  const std::string path = "/" + method.service()->full_name() + "/" + method.name();
  std::unique_ptr<grpc::GenericClientAsyncReaderWriter> call =
      stub.PrepareCall(&context, path, &queue);
  auto step = [&](auto&& start) {
    void* tag = nullptr;
    bool ok = false;
    start();
    EXPECT_TRUE(queue.Next(&tag, &ok));
    return ok;
  };
  step([&] { call->StartCall(reinterpret_cast<void*>(1)); });
  if (!method.client_streaming()) {
    grpc::Slice empty("");
    grpc::ByteBuffer request(&empty, 1);
    step([&] { call->Write(request, reinterpret_cast<void*>(2)); });
  }
  step([&] { call->WritesDone(reinterpret_cast<void*>(3)); });
  grpc::ByteBuffer answer;
  for (int i = 0; i < 100 && step([&] { call->Read(&answer, reinterpret_cast<void*>(4)); }); ++i) {
  }
  grpc::Status status;
  step([&] { call->Finish(&status, reinterpret_cast<void*>(5)); });
  queue.Shutdown();
  void* tag = nullptr;
  bool ok = false;
  while (queue.Next(&tag, &ok)) {
  }
  return status;
}

bool IsAccessError(const grpc::Status& status) {
  return status.error_code() == grpc::StatusCode::UNAUTHENTICATED ||
         status.error_code() == grpc::StatusCode::PERMISSION_DENIED;
}

TEST(AccessCli, EveryRpcChecksTheCallersRole) {
  const std::string dir = MakeTempDir("access_roles");
  ServerProcess server("", {"--no-demo-models", "--tokens", TokensFile(dir)});
  ASSERT_TRUE(server.Start());
  auto channel = grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials());
  const auto* pool = google::protobuf::DescriptorPool::generated_pool();
  int methods = 0;
  for (const char* service :
       {"affordance.v1.ModelAdmin", "affordance.v1.Perception", "affordance.v1.Replication"}) {
    const google::protobuf::ServiceDescriptor* descriptor = pool->FindServiceByName(service);
    ASSERT_NE(descriptor, nullptr) << service;
    for (int m = 0; m < descriptor->method_count(); ++m, ++methods) {
      const google::protobuf::MethodDescriptor& method = *descriptor->method(m);
      SCOPED_TRACE(method.full_name());
      const grpc::Status anonymous = CallWithEmptyRequest(channel, method, "");
      EXPECT_EQ(anonymous.error_code(), grpc::StatusCode::UNAUTHENTICATED);
      EXPECT_THAT(anonymous.error_message(), HasSubstr(method.name() + " needs credentials"));
      EXPECT_EQ(CallWithEmptyRequest(channel, method, "not-a-token").error_code(),
                grpc::StatusCode::UNAUTHENTICATED);
      const grpc::Status robot = CallWithEmptyRequest(channel, method, kRobotToken);
      if (kAdminMethods.count(method.name())) {
        EXPECT_EQ(robot.error_code(), grpc::StatusCode::PERMISSION_DENIED);
        EXPECT_THAT(robot.error_message(), HasSubstr("needs the admin role"));
      } else {
        EXPECT_FALSE(IsAccessError(robot)) << robot.error_message();
      }
      const grpc::Status admin = CallWithEmptyRequest(channel, method, kAdminToken);
      EXPECT_FALSE(IsAccessError(admin)) << admin.error_message();
    }
  }
  EXPECT_EQ(methods, 21);  // a new RPC must be added to kAdminMethods or left to robots here

  // Health stays open.
  grpc::ClientContext context;
  grpc::health::v1::HealthCheckRequest request;
  grpc::health::v1::HealthCheckResponse response;
  ASSERT_TRUE(grpc::health::v1::Health::NewStub(channel)->Check(&context, request, &response).ok());
  EXPECT_EQ(response.status(), grpc::health::v1::HealthCheckResponse::SERVING);
}

TEST(AccessCli, CliTokensComeFromAFileOrTheEnvironment) {
  const std::string dir = MakeTempDir("access_cli");
  ServerProcess server("", {"--tokens", TokensFile(dir)});
  ASSERT_TRUE(server.Start());
  const std::string ctl = AffordctlPath();
  auto as = [&](const std::string& token, std::vector<std::string> args) {
    std::vector<std::string> argv = {"/usr/bin/env", "AFFORD_TOKEN=" + token, ctl, "--server",
                                     server.address()};
    argv.insert(argv.end(), args.begin(), args.end());
    return RunCommand(argv);
  };

  const CommandResult anonymous = server.Ctl({"model", "list"});
  EXPECT_EQ(anonymous.exit_code, 1);
  EXPECT_THAT(anonymous.err, HasSubstr("UNAUTHENTICATED: ListModels needs credentials"));

  const CommandResult robot_list = as(kRobotToken, {"model", "list"});
  EXPECT_EQ(robot_list.exit_code, 0) << robot_list.err;
  EXPECT_THAT(robot_list.out, HasSubstr("mug"));
  const CommandResult robot_rm = as(kRobotToken, {"model", "rm", "mug"});
  EXPECT_EQ(robot_rm.exit_code, 1);
  EXPECT_THAT(robot_rm.err, HasSubstr("PERMISSION_DENIED: DeleteModel needs the admin role; "
                                      "the caller's role is robot"));
  EXPECT_EQ(as("guessed", {"model", "list"}).exit_code, 1);

  const std::string token_file = dir + "/admin.token";
  std::ofstream(token_file) << kAdminToken << "\n";
  const CommandResult admin_rm = server.Ctl({"--token-file", token_file, "model", "rm", "mug"});
  EXPECT_EQ(admin_rm.exit_code, 0) << admin_rm.err;
  const CommandResult after = as(kRobotToken, {"model", "show", "mug"});
  EXPECT_THAT(after.err, HasSubstr("NOT_FOUND"));

  const CommandResult on_argv = server.Ctl({"--token", kAdminToken, "model", "list"});
  EXPECT_EQ(on_argv.exit_code, 2);
  EXPECT_THAT(on_argv.err, HasSubstr("--token is not accepted"));
}

// A CA, a server certificate for 127.0.0.1, client certificates with OU=robot and OU=admin,
// and a client certificate from a CA the server does not know.
struct Certificates {
  std::string dir;
  std::string Path(const std::string& name) const { return dir + "/" + name; }
};

Certificates MakeCertificates() {
  Certificates certs{MakeTempDir("access_tls")};
  auto openssl = [&](std::vector<std::string> args) {
    args.insert(args.begin(), "openssl");
    args.insert(args.begin(), "/usr/bin/env");
    const CommandResult result = RunCommand(args, 60);
    EXPECT_EQ(result.exit_code, 0) << result.err;
  };
  const std::vector<std::string> key = {"-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1",
                                        "-nodes"};
  auto make_ca = [&](const std::string& name) {
    std::vector<std::string> args = {"req", "-x509"};
    args.insert(args.end(), key.begin(), key.end());
    args.insert(args.end(), {"-keyout", certs.Path(name + ".key"), "-out",
                             certs.Path(name + ".pem"), "-days", "2", "-subj", "/CN=" + name});
    openssl(args);
  };
  auto make_signed = [&](const std::string& name, const std::string& subject, const std::string& ca,
                         const std::string& extensions) {
    std::vector<std::string> args = {"req"};
    args.insert(args.end(), key.begin(), key.end());
    args.insert(args.end(), {"-keyout", certs.Path(name + ".key"), "-out",
                             certs.Path(name + ".csr"), "-subj", subject});
    openssl(args);
    std::vector<std::string> sign = {"x509",
                                     "-req",
                                     "-in",
                                     certs.Path(name + ".csr"),
                                     "-CA",
                                     certs.Path(ca + ".pem"),
                                     "-CAkey",
                                     certs.Path(ca + ".key"),
                                     "-CAcreateserial",
                                     "-days",
                                     "2",
                                     "-out",
                                     certs.Path(name + ".pem")};
    if (!extensions.empty()) {
      std::ofstream(certs.Path(name + ".ext")) << extensions << "\n";
      sign.insert(sign.end(), {"-extfile", certs.Path(name + ".ext")});
    }
    openssl(sign);
  };
  make_ca("ca");
  make_ca("other_ca");
  make_signed("server", "/CN=localhost", "ca", "subjectAltName=IP:127.0.0.1,DNS:localhost");
  make_signed("robot", "/CN=arm-7/OU=robot", "ca", "");
  make_signed("admin", "/CN=operator/OU=admin", "ca", "");
  make_signed("stranger", "/CN=stranger/OU=admin", "other_ca", "");
  return certs;
}

TEST(AccessCli, TlsAndMutualTlsWithRolesFromCertificates) {
  const Certificates certs = MakeCertificates();
  {
    ServerProcess server("",
                         {"--no-demo-models", "--tls-cert", certs.Path("server.pem"), "--tls-key",
                          certs.Path("server.key"), "--tokens", TokensFile(certs.dir)});
    ASSERT_TRUE(server.Start());
    const std::string token_file = certs.Path("robot.token");
    std::ofstream(token_file) << kRobotToken;
    const CommandResult over_tls =
        server.Ctl({"--tls-ca", certs.Path("ca.pem"), "--token-file", token_file, "model", "list"});
    EXPECT_EQ(over_tls.exit_code, 0) << over_tls.err;
    EXPECT_THAT(over_tls.out, HasSubstr("0 models"));
    const CommandResult plaintext = server.Ctl({"--token-file", token_file, "model", "list"});
    EXPECT_EQ(plaintext.exit_code, 1);
    EXPECT_THAT(plaintext.err, HasSubstr("UNAVAILABLE"));
    const CommandResult wrong_ca = server.Ctl(
        {"--tls-ca", certs.Path("other_ca.pem"), "--token-file", token_file, "model", "list"});
    EXPECT_EQ(wrong_ca.exit_code, 1);
    EXPECT_THAT(wrong_ca.err, HasSubstr("UNAVAILABLE"));
  }
  ServerProcess server("", {"--no-demo-models", "--tls-cert", certs.Path("server.pem"), "--tls-key",
                            certs.Path("server.key"), "--tls-client-ca", certs.Path("ca.pem"),
                            "--client-cert-roles"});
  ASSERT_TRUE(server.Start());
  auto with_cert = [&](const std::string& name, std::vector<std::string> args) {
    std::vector<std::string> argv = {"--tls-ca", certs.Path("ca.pem")};
    if (!name.empty()) {
      argv.insert(argv.end(), {"--tls-cert", certs.Path(name + ".pem"), "--tls-key",
                               certs.Path(name + ".key")});
    }
    argv.insert(argv.end(), args.begin(), args.end());
    return server.Ctl(argv);
  };
  const CommandResult no_cert = with_cert("", {"model", "list"});
  EXPECT_EQ(no_cert.exit_code, 1);
  EXPECT_THAT(no_cert.err, HasSubstr("UNAVAILABLE"));
  const CommandResult stranger = with_cert("stranger", {"model", "list"});
  EXPECT_EQ(stranger.exit_code, 1);
  EXPECT_THAT(stranger.err, HasSubstr("UNAVAILABLE"));
  const CommandResult robot_list = with_cert("robot", {"model", "list"});
  EXPECT_EQ(robot_list.exit_code, 0) << robot_list.err;
  const CommandResult robot_rm = with_cert("robot", {"model", "rm", "nothing"});
  EXPECT_THAT(robot_rm.err, HasSubstr("PERMISSION_DENIED: DeleteModel needs the admin role"));
  const CommandResult admin_rm = with_cert("admin", {"model", "rm", "nothing"});
  EXPECT_THAT(admin_rm.err, HasSubstr("NOT_FOUND: no model named 'nothing'"));
}

TEST(AccessCli, CredentialSettingsThatCannotWorkAreRefusedAtStart) {
  const std::string dir = MakeTempDir("access_start");
  const std::string db = dir + "/m.db";
  // Refused before it binds: no test listens beyond loopback.
  const CommandResult remote = RunCommand({AffordDPath(), "--listen", "0.0.0.0:0", "--db", db}, 30);
  EXPECT_EQ(remote.exit_code, 2);
  EXPECT_THAT(remote.err, HasSubstr("refusing to listen on 0.0.0.0:0 without credentials"));
  EXPECT_THAT(remote.err, HasSubstr("--allow-insecure-remote"));
  // The console is held to the same rule.
  const CommandResult remote_console = RunCommand(
      {AffordDPath(), "--listen", "127.0.0.1:0", "--console", "0.0.0.0:0", "--db", db}, 30);
  EXPECT_EQ(remote_console.exit_code, 2);
  EXPECT_THAT(remote_console.err, HasSubstr("refusing to listen on 0.0.0.0:0 without credentials"));
  // Mutual TLS alone gives a browser no way to show its role.
  const CommandResult console_without_tokens =
      RunCommand({AffordDPath(), "--listen", "127.0.0.1:0", "--console", "127.0.0.1:0", "--db", db,
                  "--tls-cert", dir + "/none.pem", "--tls-key", dir + "/none.key",
                  "--tls-client-ca", dir + "/none.pem"},
                 30);
  EXPECT_EQ(console_without_tokens.exit_code, 2);
  EXPECT_THAT(console_without_tokens.err, HasSubstr("--console needs --tokens"));

  std::ofstream(dir + "/bad_tokens") << "admin 1234\n";
  const CommandResult bad_tokens = RunCommand(
      {AffordDPath(), "--listen", "127.0.0.1:0", "--db", db, "--tokens", dir + "/bad_tokens"}, 30);
  EXPECT_EQ(bad_tokens.exit_code, 2);
  EXPECT_THAT(bad_tokens.err, HasSubstr("tokens line 1 is not 'admin SHA256HEX'"));

  const CommandResult key_only = RunCommand(
      {AffordDPath(), "--listen", "127.0.0.1:0", "--db", db, "--tls-key", dir + "/k.pem"}, 30);
  EXPECT_EQ(key_only.exit_code, 2);
  EXPECT_THAT(key_only.err, HasSubstr("--tls-cert and --tls-key go together"));

  const CommandResult missing_cert =
      RunCommand({AffordDPath(), "--listen", "127.0.0.1:0", "--db", db, "--tls-cert",
                  dir + "/none.pem", "--tls-key", dir + "/none.key"},
                 30);
  EXPECT_EQ(missing_cert.exit_code, 2);
  EXPECT_THAT(missing_cert.err, HasSubstr("cannot read the TLS certificate"));
  EXPECT_FALSE(std::filesystem::exists(db)) << "refused before the database was opened";
}

}  // namespace
}  // namespace afford::testing
