#pragma once
// The demo models (sim/demo_models) registered in a running affordd through the real affordctl,
// and analysed here as the server analyses them, so that a test knows each model's mesh and
// stable poses in the server's frame. Used by the integration suites.

#include <string>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/stable_poses/stable_poses.h"
#include "tests/testing/server_process.h"

namespace afford::testing {

struct KnownModel {
  std::string name;
  TriangleMesh mesh;  // as the server imports it
  StablePoseResult poses;
};

// Writes each demo model named in `names` to DIR/NAME.ply (with its part labels where it has
// them, registered with --parts-property label) and adds it with `affordctl model add` and
// `add_flags` (e.g. --wait). False with `error` set when a model is unknown or refused.
bool RegisterDemoModels(const ServerProcess& server, const std::string& dir,
                        const std::vector<std::string>& names,
                        const std::vector<std::string>& add_flags, std::vector<KnownModel>* models,
                        std::string* error);

}  // namespace afford::testing
