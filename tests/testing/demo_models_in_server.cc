#include "tests/testing/demo_models_in_server.h"

#include <algorithm>
#include <fstream>

#include "core/geometry/mesh_io.h"
#include "core/parts/part_label_import.h"
#include "core/stable_poses/model_analysis.h"
#include "sim/demo_models.h"

namespace afford::testing {

bool RegisterDemoModels(const ServerProcess& server, const std::string& dir,
                        const std::vector<std::string>& names,
                        const std::vector<std::string>& add_flags, std::vector<KnownModel>* models,
                        std::string* error) {
  size_t registered = 0;
  for (const DemoModel& demo : MakeDemoModels()) {
    if (std::find(names.begin(), names.end(), demo.name) == names.end()) continue;
    const bool parts = !demo.part_labels.empty();
    const std::string ply =
        parts ? WriteLabelledPlyBinary(demo.mesh, demo.part_labels) : WritePlyBinary(demo.mesh);
    const std::string path = dir + "/" + demo.name + ".ply";
    std::ofstream(path, std::ios::binary) << ply;
    std::vector<std::string> add = {"model", "add", path};
    if (parts) add.insert(add.end(), {"--parts-property", "label"});
    add.insert(add.end(), add_flags.begin(), add_flags.end());
    const CommandResult added = server.Ctl(add);
    if (added.exit_code != 0) {
      *error = demo.name + ": " + added.err;
      return false;
    }
    ModelAnalysisOptions options;
    options.import.format = "ply";
    auto analysis = AnalyzeModel(ply, options);
    if (!analysis.ok()) {
      *error = demo.name + ": " + std::string(analysis.status().message());
      return false;
    }
    models->push_back({demo.name, analysis->imported.mesh, analysis->stable});
    ++registered;
  }
  if (registered != names.size()) {
    *error = "some of the names are not demo models";
    return false;
  }
  return true;
}

}  // namespace afford::testing
