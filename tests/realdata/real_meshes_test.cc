// Real public meshes from ../shared/data/meshes, registered through the real affordd and
// affordctl. Skips, saying why, when the data folder is absent (a clone outside this
// workplace); CI always has it.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "tests/testing/server_process.h"
#include "tests/testing/shared_data.h"

namespace afford {
namespace {

using ::afford::testing::CommandResult;
using ::afford::testing::ServerProcess;
using nlohmann::json;
namespace fs = std::filesystem;

fs::path DataDir() { return afford::testing::SharedDataDir(); }

// Columns of a simple CSV with a header row (no quoted commas in these manifests).
std::vector<std::map<std::string, std::string>> ReadCsv(const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  auto split = [](const std::string& s) {
    std::vector<std::string> out(1);
    for (char c : s) {
      if (c == ',')
        out.emplace_back();
      else if (c != '\r')
        out.back().push_back(c);
    }
    return out;
  };
  const std::vector<std::string> header = split(line);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const std::vector<std::string> fields = split(line);
    std::map<std::string, std::string> row;
    for (size_t i = 0; i < header.size() && i < fields.size(); ++i) row[header[i]] = fields[i];
    rows.push_back(row);
  }
  return rows;
}

double AngleDeg(const json& up, int axis, double sign) {
  return std::acos(std::clamp(sign * up[axis].get<double>(), -1.0, 1.0)) * 180.0 / M_PI;
}

class RealMeshesTest : public ::testing::TestWithParam<std::string> {};

// Every mesh registers, and one of its stable poses is upright: `up` within 5 degrees of the
// manifest's up axis (all these objects stand on their base; the basketball, a 1860-face
// polyhedron, has a face 2.5 degrees from +Y). Bounding-box height matches the catalogue.
TEST_P(RealMeshesTest, EveryMeshRegistersAndCanStandUpright) {
  const fs::path folder = DataDir() / "meshes" / GetParam();
  ASSERT_TRUE(fs::exists(folder / "manifest.csv"))
      << "real data not found at " << folder << " (set AFFORD_SHARED_DATA)";
  ServerProcess server("", {"--no-demo-models", "--view-threads", "0"});
  ASSERT_TRUE(server.Start());
  CommandResult r =
      server.Ctl({"--json", "--quiet", "model", "add", (folder / "manifest.csv").string()});
  const json batch = json::parse(r.out);
  const auto rows = ReadCsv(folder / "manifest.csv");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(batch["failed"], 0);
  ASSERT_EQ(batch["results"].size(), rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    const json& result = batch["results"][i];
    ASSERT_TRUE(result["ok"].get<bool>()) << result;
    const json& model = result["model"];
    const std::string up_axis = rows[i].at("up_axis");
    const int axis = up_axis[1] - 'X';
    const double sign = up_axis[0] == '+' ? 1.0 : -1.0;
    double best = 180;
    for (const json& pose : model["stable_poses"])
      best = std::min(best, AngleDeg(pose["up"], axis, sign));
    EXPECT_LT(best, 5.0) << model["name"] << " has no upright stable pose";
    double total = 0;
    for (const json& pose : model["stable_poses"]) total += pose["probability"].get<double>();
    EXPECT_NEAR(total, 1.0, 1e-6) << model["name"];
    if (rows[i].count("height_m") && !rows[i].at("height_m").empty()) {
      const double height =
          model["bbox_max"][axis].get<double>() - model["bbox_min"][axis].get<double>();
      const double expected = std::stod(rows[i].at("height_m"));
      EXPECT_NEAR(height, expected, 0.05 * expected) << model["name"] << ": units wrong?";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(SharedData, RealMeshesTest, ::testing::Values("furniture", "ycb"));

}  // namespace
}  // namespace afford
