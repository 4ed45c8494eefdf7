#pragma once
// The demo models the server registers on a new database, made procedurally: upright with +Z
// up, resting on z = 0, in metres; some carry part labels (paper 001).

#include <string>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/geometry/part_labels.h"

namespace afford {

struct DemoModel {
  std::string name;
  std::string category;
  TriangleMesh mesh;
  std::vector<PartLabel> part_labels;  // one per vertex; empty for models without parts
};

// box, can, ball, mug, bowl, bottle, chair, stool, table, then the tools hammer, knife,
// spoon, spatula. Mug, bowl, bottle, can and the tools carry part labels (paper 001): mug
// handle Grasp, outside Wrap-grasp, inside Contain; hammer handle Grasp, head Pound; knife
// blade Cut, handle Grasp; spoon bowl Scoop, handle Grasp; spatula blade Support, handle
// Grasp.
std::vector<DemoModel> MakeDemoModels();

}  // namespace afford
