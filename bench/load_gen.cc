// A bounded load generator: N robot clients stream depth frames over RecognizeStream while an
// admin adds (and replaces) models and retrains, for a fixed time against a running affordd. Prints
// latency percentiles, throughput, refusals by code, and the server's memory over time (from
// /proc/PID/status), as a Markdown summary and a CSV of the memory samples.
//
// Usage: load_gen --server ADDR --server-pid PID --frames DIR --fx F --fy F --cx C --cy C
//          [--depth-scale S] [--robots N] [--seconds T] [--add-every-s A] [--retrain-every-s R]
//          [--memory-csv FILE]
// DIR holds 16-bit depth PNGs (*-depth.png or *.png); each robot cycles through them.
// --robots 0 runs the admin alone (what model changes and retrains cost the server's memory).

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include "client/affordance_client.h"
#include "core/geometry/mesh_io.h"
#include "sim/procedural_families.h"

namespace {

namespace pb = ::affordance::v1;
using Clock = std::chrono::steady_clock;

struct Args {
  std::string server, frames_dir, memory_csv;
  int server_pid = 0, robots = 4, seconds = 60, add_every_s = 20, retrain_every_s = 60;
  double fx = 0, fy = 0, cx = 0, cy = 0, depth_scale = 1000;
};

bool ParseArgs(int argc, char** argv, Args& a) {
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i], value = argv[i + 1];
    if (flag == "--server")
      a.server = value;
    else if (flag == "--server-pid")
      a.server_pid = std::stoi(value);
    else if (flag == "--frames")
      a.frames_dir = value;
    else if (flag == "--memory-csv")
      a.memory_csv = value;
    else if (flag == "--robots")
      a.robots = std::stoi(value);
    else if (flag == "--seconds")
      a.seconds = std::stoi(value);
    else if (flag == "--add-every-s")
      a.add_every_s = std::stoi(value);
    else if (flag == "--retrain-every-s")
      a.retrain_every_s = std::stoi(value);
    else if (flag == "--fx")
      a.fx = std::stod(value);
    else if (flag == "--fy")
      a.fy = std::stod(value);
    else if (flag == "--cx")
      a.cx = std::stod(value);
    else if (flag == "--cy")
      a.cy = std::stod(value);
    else if (flag == "--depth-scale")
      a.depth_scale = std::stod(value);
    else
      return false;
  }
  return !a.server.empty() && !a.frames_dir.empty() && a.fx > 0 && a.robots >= 0 && a.seconds > 0 &&
         a.robots <= 256 && a.seconds <= 24 * 3600;
}

std::vector<pb::DepthFrame> LoadFrames(const Args& a) {
  std::vector<std::string> paths;
  for (const auto& entry : std::filesystem::directory_iterator(a.frames_dir)) {
    const std::string name = entry.path().filename().string();
    const bool depth = name.size() > 4 && name.substr(name.size() - 4) == ".png" &&
                       name.find("color") == std::string::npos;
    if (depth) paths.push_back(entry.path().string());
  }
  std::sort(paths.begin(), paths.end());
  std::vector<pb::DepthFrame> frames;
  for (const std::string& path : paths) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream bytes;
    bytes << in.rdbuf();
    const std::string png = bytes.str();
    if (png.size() < 24) continue;
    auto be32 = [&](size_t at) {
      return (static_cast<uint32_t>(static_cast<uint8_t>(png[at])) << 24) |
             (static_cast<uint32_t>(static_cast<uint8_t>(png[at + 1])) << 16) |
             (static_cast<uint32_t>(static_cast<uint8_t>(png[at + 2])) << 8) |
             static_cast<uint32_t>(static_cast<uint8_t>(png[at + 3]));
    };
    pb::DepthFrame frame;
    frame.set_width_px(static_cast<int>(be32(16)));
    frame.set_height_px(static_cast<int>(be32(20)));
    frame.set_encoding(pb::DEPTH_PNG16);
    frame.set_depth_units_per_m(a.depth_scale);
    frame.set_data(png);
    frame.mutable_intrinsics()->set_fx_px(a.fx);
    frame.mutable_intrinsics()->set_fy_px(a.fy);
    frame.mutable_intrinsics()->set_cx_px(a.cx);
    frame.mutable_intrinsics()->set_cy_px(a.cy);
    frames.push_back(std::move(frame));
  }
  return frames;
}

double ResidentMb(int pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atof(line.c_str() + 6) / 1024;
  }
  return 0;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * v.size()))];
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  if (!ParseArgs(argc, argv, args)) {
    std::cerr << "usage: load_gen --server ADDR --server-pid PID --frames DIR --fx F --fy F --cx C "
                 "--cy C [--depth-scale S] [--robots N] [--seconds T] [--add-every-s A] "
                 "[--retrain-every-s R] [--memory-csv FILE]\n";
    return 2;
  }
  const std::vector<pb::DepthFrame> frames = LoadFrames(args);
  if (frames.empty()) {
    std::cerr << "load_gen: no depth PNGs in " << args.frames_dir << "\n";
    return 2;
  }
  afford::client::ClientOptions options;
  options.server = args.server;
  options.deadline_s = args.seconds + 60;

  const auto start = Clock::now();
  const auto end = start + std::chrono::seconds(args.seconds);
  std::mutex mutex;
  std::vector<double> latencies_ms;
  std::map<std::string, int> refusals;  // code -> count
  std::atomic<int64_t> answered{0};

  std::vector<std::thread> robots;
  for (int r = 0; r < args.robots; ++r) {
    robots.emplace_back([&, r] {
      afford::client::AffordanceClient client(options);
      size_t next = static_cast<size_t>(r);
      while (Clock::now() < end) {
        Clock::time_point sent;
        int64_t id = 0;
        const grpc::Status status = client.RecognizeStream(
            [&](pb::RecognizeRequest* request) {
              if (Clock::now() >= end) return false;
              *request->mutable_frame() = frames[next++ % frames.size()];
              request->set_frame_id(++id);
              sent = Clock::now();
              return true;
            },
            [&](const pb::RecognizeResponse&) {
              const double ms =
                  std::chrono::duration<double, std::milli>(Clock::now() - sent).count();
              ++answered;
              std::lock_guard<std::mutex> lock(mutex);
              latencies_ms.push_back(ms);
              return true;
            });
        if (!status.ok()) {
          {
            std::lock_guard<std::mutex> lock(mutex);
            ++refusals[afford::client::StatusCodeName(status.error_code())];
          }
          // A refused robot waits a little before it streams again.
          std::this_thread::sleep_for(std::chrono::milliseconds(200));
        }
      }
    });
  }

  // The admin: every A s uploads one of three procedural mugs in turn, replacing it after the
  // first round (the catalogue stays the same size: memory must stay flat), and retrains every
  // R s.
  std::vector<double> add_ms;
  int retrains = 0, admin_errors = 0;
  std::thread admin([&] {
    afford::client::AffordanceClient client(options);
    const std::vector<afford::ProceduralModel> models =
        afford::MakeProceduralFamily("mug", std::max(1, args.seconds / args.add_every_s + 1), 9);
    constexpr size_t kNames = 3;
    size_t added = 0;
    auto next_add = start + std::chrono::seconds(args.add_every_s);
    auto next_retrain = start + std::chrono::seconds(args.retrain_every_s);
    while (Clock::now() < end) {
      if (Clock::now() >= next_add && added < models.size()) {
        pb::MeshHeader header;
        header.set_name("load_mug_" + std::to_string(added % kNames));
        header.set_replace(true);
        header.set_category(models[added].category);
        header.set_format("ply");
        pb::AddModelResponse response;
        const auto t = Clock::now();
        const grpc::Status s =
            client.AddModel(header, afford::WritePlyBinary(models[added].mesh), &response);
        add_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t).count());
        admin_errors += !s.ok();
        ++added;
        next_add += std::chrono::seconds(args.add_every_s);
      }
      if (Clock::now() >= next_retrain) {
        pb::RetrainRequest request;
        pb::Job job;
        const grpc::Status s = client.Retrain(request, &job);
        admin_errors += !s.ok();
        retrains += s.ok();
        next_retrain += std::chrono::seconds(args.retrain_every_s);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });

  // Memory every 5 s, and a progress line.
  std::vector<std::pair<double, double>> memory;  // (s, MB)
  while (Clock::now() < end) {
    const double t = std::chrono::duration<double>(Clock::now() - start).count();
    memory.emplace_back(t, args.server_pid > 0 ? ResidentMb(args.server_pid) : 0);
    std::fprintf(stderr, "\rload_gen: %4.0f / %d s, %lld frames answered, server %.0f MB   ", t,
                 args.seconds, static_cast<long long>(answered.load()), memory.back().second);
    std::this_thread::sleep_for(std::chrono::seconds(5));
  }
  for (std::thread& robot : robots) robot.join();
  admin.join();
  std::this_thread::sleep_for(std::chrono::seconds(3));  // idle: memory handed back
  const double elapsed_s = std::chrono::duration<double>(Clock::now() - start).count() - 3;
  memory.emplace_back(elapsed_s + 3, args.server_pid > 0 ? ResidentMb(args.server_pid) : 0);
  std::fprintf(stderr, "\n");

  if (!args.memory_csv.empty()) {
    std::ofstream csv(args.memory_csv);
    csv << "seconds,server_rss_mb\n";
    for (const auto& [t, mb] : memory) csv << t << "," << mb << "\n";
  }
  double first_half = 0, second_half = 0;
  int n_first = 0, n_second = 0;
  for (const auto& [t, mb] : memory) {
    if (t < 10) continue;  // warm-up
    (t < args.seconds / 2.0 ? first_half : second_half) += mb;
    ++(t < args.seconds / 2.0 ? n_first : n_second);
  }
  std::printf(
      "| robots | seconds | frames answered | frames/s | p50 ms | p99 ms | max ms | "
      "refused | models added (median ms) | retrains | admin errors | server MB: "
      "first half, second half, after |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::string refused;
  for (const auto& [code, count] : refusals) refused += code + " " + std::to_string(count) + " ";
  std::printf(
      "| %d | %d | %lld | %.1f | %.0f | %.0f | %.0f | %s | %zu (%.0f) | %d | %d | %.0f, "
      "%.0f, %.0f |\n",
      args.robots, args.seconds, static_cast<long long>(answered.load()),
      answered.load() / elapsed_s, Percentile(latencies_ms, 0.5), Percentile(latencies_ms, 0.99),
      Percentile(latencies_ms, 1.0), refused.empty() ? "none" : refused.c_str(), add_ms.size(),
      Percentile(add_ms, 0.5), retrains, admin_errors, n_first ? first_half / n_first : 0,
      n_second ? second_half / n_second : 0, memory.back().second);
  return 0;
}
