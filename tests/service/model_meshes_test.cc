#include "service/model_meshes.h"

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"

namespace afford {
namespace {

// A triangle in a PLY whose vertices carry the colours given.
std::string TrianglePly(const std::vector<Rgb>& colours) {
  std::string out =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const char* corners[] = {"0 0 0", "0.1 0 0", "0 0.1 0"};
  for (int v = 0; v < 3; ++v) {
    absl::StrAppend(&out, corners[v], " ", colours[v].r, " ", colours[v].g, " ", colours[v].b,
                    "\n");
  }
  return out + "3 0 1 2\n";
}

storage::ModelRecord Record(const std::string& ply, bool part_labelled) {
  storage::ModelRecord model;
  model.name = "triangle";
  model.mesh_format = "ply";
  model.scale_to_m = 1;
  model.mesh_bytes = ply;
  if (part_labelled) model.part_labels = std::string(3, '\1');
  return model;
}

TEST(SurfaceColoursTest, VertexColoursAreTheSurfacesUnlessTheyAreItsPartLabels) {
  // Contain, Cut and Grasp in the labels' palette.
  const std::vector<Rgb> palette = {{255, 255, 0}, {255, 0, 0}, {0, 255, 0}};
  const std::vector<Rgb> painted = {{200, 40, 40}, {255, 0, 0}, {40, 60, 200}};
  for (const auto& [colours, labelled, expected] :
       std::vector<std::tuple<std::vector<Rgb>, bool, bool>>{
           {palette, true, false},  // the part labels, as colours
           {palette, false, true},  // no part labels: what the file says is its colour
           {painted, true, true},   // labelled otherwise, and painted
       }) {
    const storage::ModelRecord model = Record(TrianglePly(colours), labelled);
    auto mesh = ImportStoredMesh(model);
    ASSERT_TRUE(mesh.ok()) << mesh.status();
    const std::vector<Rgb> surface = SurfaceColours(model, *mesh);
    EXPECT_EQ(surface.size(), expected ? 3u : 0u) << "labelled " << labelled;
  }
}

TEST(SurfaceColoursTest, AMeshWithoutColoursHasNone) {
  storage::ModelRecord model = Record(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n0.1 0 0\n0 0.1 0\n3 0 1 2\n",
      false);
  auto mesh = ImportStoredMesh(model);
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  EXPECT_TRUE(SurfaceColours(model, *mesh).empty());
}

}  // namespace
}  // namespace afford
