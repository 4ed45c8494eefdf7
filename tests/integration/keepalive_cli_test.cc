// Keepalive through the real server: a robot whose network vanishes without closing its
// connection (out of Wi-Fi range) has its stream ended by the server's pings, while a robot
// that is quiet but reachable keeps its stream. Between the client and the server runs a TCP
// relay on loopback that can be frozen: it keeps both sockets open and stops passing bytes,
// as a dead radio link does.

#include <arpa/inet.h>
#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <climits>
#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <thread>

#include "affordance/v1/affordance.grpc.pb.h"
#include "tests/testing/server_process.h"

namespace afford::testing {
namespace {

namespace pb = ::affordance::v1;

// Relays one TCP connection at a time from a loopback port to `target_port`.
class FreezableRelay {
 public:
  explicit FreezableRelay(int target_port) : target_port_(target_port) {
    listener_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t size = sizeof address;
    if (bind(listener_, reinterpret_cast<sockaddr*>(&address), size) != 0 ||
        listen(listener_, 4) != 0 ||
        getsockname(listener_, reinterpret_cast<sockaddr*>(&address), &size) != 0) {
      return;
    }
    port_ = ntohs(address.sin_port);
    thread_ = std::thread([this] { Run(); });
  }
  ~FreezableRelay() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    close(listener_);
  }
  int port() const { return port_; }
  // From now on no byte passes either way; both connections stay open.
  void Freeze() { frozen_ = true; }
  // Freezes once `bytes` have passed from the client to the server (the link dies mid-frame).
  void FreezeAfterClientBytes(size_t bytes) { freeze_after_ = bytes; }

 private:
  void Run() {
    int client = -1, server = -1;
    char buffer[1 << 16];
    while (!stop_) {
      pollfd fds[3] = {{listener_, POLLIN, 0}, {client, POLLIN, 0}, {server, POLLIN, 0}};
      if (frozen_) fds[1].fd = fds[2].fd = -1;
      if (poll(fds, 3, 50) <= 0) continue;
      if ((fds[0].revents & POLLIN) && client < 0) {
        client = accept(listener_, nullptr, nullptr);
        server = socket(AF_INET, SOCK_STREAM, 0);
        sockaddr_in to{};
        to.sin_family = AF_INET;
        to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        to.sin_port = htons(static_cast<uint16_t>(target_port_));
        if (connect(server, reinterpret_cast<sockaddr*>(&to), sizeof to) != 0) break;
      }
      for (int from = 1; from <= 2; ++from) {
        if (!(fds[from].revents & (POLLIN | POLLHUP))) continue;
        const ssize_t n = read(fds[from].fd, buffer, sizeof buffer);
        if (n <= 0) {
          stop_ = true;
          break;
        }
        const int to = from == 1 ? server : client;
        if (from == 1 && (client_bytes_ += static_cast<size_t>(n)) >= freeze_after_)
          frozen_ = true;  // this read still passes
        for (ssize_t sent = 0; sent < n;) {
          const ssize_t m = write(to, buffer + sent, static_cast<size_t>(n - sent));
          if (m <= 0) break;
          sent += m;
        }
      }
    }
    if (client >= 0) close(client);
    if (server >= 0) close(server);
  }

  const int target_port_;
  int listener_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false}, frozen_{false};
  std::atomic<size_t> freeze_after_{SIZE_MAX};
  size_t client_bytes_ = 0;
  std::thread thread_;
};

int PortOf(const std::string& address) { return std::stoi(address.substr(address.rfind(':') + 1)); }

// Whether the server's log has recorded the end of a RecognizeStream call.
bool StreamEnded(const ServerProcess& server) {
  return server.StderrText().find("\"method\":\"/affordance.v1.Perception/RecognizeStream\"") !=
         std::string::npos;
}

class KeepaliveTest : public ::testing::Test {
 protected:
  // Pings every second, a connection dropped half a second after an unanswered one.
  void SetUp() override {
    ASSERT_TRUE(server_.Start());
    relay_ = std::make_unique<FreezableRelay>(PortOf(server_.address()));
    ASSERT_GT(relay_->port(), 0);
    // The client itself never pings here: only the server's pings can find a dead link.
    grpc::ChannelArguments args;
    args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, 3'600'000);
    channel_ = grpc::CreateCustomChannel("127.0.0.1:" + std::to_string(relay_->port()),
                                         grpc::InsecureChannelCredentials(), args);
    stub_ = pb::Perception::NewStub(channel_);
    stream_ = stub_->RecognizeStream(&context_);
    ASSERT_TRUE(
        channel_->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(10)));
    // A streaming robot waits for answers on a reader thread. That wait is also what lets the
    // client answer pings at once: a synchronous gRPC client outside any call reads its socket
    // only every 5 s (its backup poller).
    reader_ = std::thread([this] {
      pb::RecognizeResponse response;
      while (stream_->Read(&response)) {
      }
    });
  }
  void TearDown() override {
    context_.TryCancel();
    if (reader_.joinable()) reader_.join();
    if (stream_) finished_ = stream_->Finish();
    relay_.reset();
  }

  ServerProcess server_{"", {"--no-demo-models", "--keepalive-s", "1", "--log-format", "json"}};
  std::unique_ptr<FreezableRelay> relay_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<pb::Perception::Stub> stub_;
  grpc::ClientContext context_;
  std::unique_ptr<grpc::ClientReaderWriter<pb::RecognizeRequest, pb::RecognizeResponse>> stream_;
  std::thread reader_;
  grpc::Status finished_;
};

TEST_F(KeepaliveTest, AQuietRobotKeepsItsStream) {
  // Six ping periods without a frame: each ping is answered, the stream stays.
  std::this_thread::sleep_for(std::chrono::seconds(6));
  EXPECT_FALSE(StreamEnded(server_)) << server_.StderrText();
  // And it still carries a frame: an empty one is refused in the server's words.
  ASSERT_TRUE(stream_->Write(pb::RecognizeRequest()));
  reader_.join();
  const grpc::Status status = stream_->Finish();
  stream_.reset();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << status.error_message();
  EXPECT_THAT(status.error_message(), ::testing::HasSubstr("RecognizeRequest has no frame"));
}

TEST_F(KeepaliveTest, ARobotWhoseLinkDiedHasItsStreamEnded) {
  // Five pings answered first: the server keeps pinging a stream that carries no data.
  std::this_thread::sleep_for(std::chrono::seconds(5));
  ASSERT_FALSE(StreamEnded(server_));
  relay_->Freeze();
  // The next ping goes unanswered: the server drops the connection and ends the call within
  // about a ping period and a half; 15 s bounds the wait.
  const auto frozen_at = std::chrono::steady_clock::now();
  while (!StreamEnded(server_) &&
         std::chrono::steady_clock::now() - frozen_at < std::chrono::seconds(15)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(StreamEnded(server_)) << server_.StderrText();
}

// The CLIs ping too: `afford --keepalive-s 1` whose link dies in the middle of a frame gives up
// with UNAVAILABLE within about a ping period and a half (10 s bounds the wait: with the
// default 30 s it takes 15 s more); a bad value is refused.
TEST(CliKeepaliveTest, AClientWhoseLinkDiedGivesUp) {
  // The server itself pings too rarely to matter here.
  ServerProcess server("", {"--no-demo-models", "--keepalive-s", "600"});
  ASSERT_TRUE(server.Start());
  FreezableRelay relay(PortOf(server.address()));
  ASSERT_GT(relay.port(), 0);
  relay.FreezeAfterClientBytes(100'000);
  // A frame of noise, which does not compress: about 600 KB as a PNG.
  cv::Mat depth(480, 640, CV_16UC1);
  cv::randu(depth, 500, 3000);
  const std::string frame = MakeTempDir("afford_keepalive_") + "/noise.png";
  ASSERT_TRUE(cv::imwrite(frame, depth));
  const std::vector<std::string> call = {
      AffordPath(), "--server",      "127.0.0.1:" + std::to_string(relay.port()),
      "stream",     frame,           "--fx",
      "525",        "--fy",          "525",
      "--cx",       "319.5",         "--cy",
      "239.5",      "--deadline-ms", "60000"};
  std::vector<std::string> pinging = call;
  pinging.insert(pinging.begin() + 3, {"--keepalive-s", "1"});
  const CommandResult r = RunCommand(pinging, 10);
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_THAT(r.err, ::testing::HasSubstr("UNAVAILABLE")) << r.err;
  EXPECT_THAT(r.err, ::testing::Not(::testing::HasSubstr("DEADLINE_EXCEEDED"))) << r.err;

  std::vector<std::string> bad = call;
  bad.insert(bad.begin() + 3, {"--keepalive-s", "0"});
  const CommandResult refused = RunCommand(bad, 30);
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_THAT(refused.err, ::testing::HasSubstr(
                               "--keepalive-s must be a whole number of seconds from 1 to 3600, "
                               "not '0'"));
  std::filesystem::remove_all(std::filesystem::path(frame).parent_path());
}

}  // namespace
}  // namespace afford::testing
