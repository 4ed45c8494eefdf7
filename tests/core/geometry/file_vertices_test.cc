#include "core/geometry/file_vertices.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/geometry/mesh_io.h"
#include "tests/testing/status_matchers.h"

namespace afford {
namespace {

using ::afford::testing::IsOk;

// A square of two triangles whose corner 0 is listed twice (ImportMesh welds the copies), in
// centimetres, each vertex with its colour.
constexpr char kColouredPly[] =
    "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
    "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
    "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
    "0 0 0 255 0 0\n10 0 0 0 255 0\n10 10 0 0 0 255\n0 10 0 10 20 30\n0 0 0 255 0 0\n"
    "3 0 1 2\n3 4 2 3\n";

constexpr char kColouredObj[] =
    "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 1 0 0.5 0.5 0.5\nf 1 2 3\nf 1 3 4\n";

TriangleMesh Imported(const std::string& bytes, const std::string& format, double scale) {
  MeshImportOptions options;
  options.format = format;
  options.scale_to_m = scale;
  auto mesh = ImportMesh(bytes, options);
  EXPECT_THAT(mesh, IsOk());
  return mesh.ok() ? mesh->mesh : TriangleMesh{};
}

// The colour of the imported vertex at `at` (metres).
Rgb ColourAt(const TriangleMesh& mesh, const std::vector<Rgb>& colours, const Eigen::Vector3d& at) {
  for (size_t v = 0; v < mesh.vertices.size(); ++v) {
    if ((mesh.vertices[v] - at).norm() < 1e-9) return colours[v];
  }
  ADD_FAILURE() << "no vertex at " << at.transpose();
  return {};
}

TEST(FileVerticesTest, PlyColoursFollowTheWeldedVertices) {
  const TriangleMesh mesh = Imported(kColouredPly, "ply", 0.01);
  ASSERT_EQ(mesh.vertices.size(), 4u);
  auto colours = VertexColours(kColouredPly, "PLY", 0.01, mesh);
  ASSERT_THAT(colours, IsOk());
  ASSERT_EQ(colours->size(), 4u);
  EXPECT_EQ(ColourAt(mesh, *colours, {0, 0, 0}), (Rgb{255, 0, 0}));
  EXPECT_EQ(ColourAt(mesh, *colours, {0.1, 0, 0}), (Rgb{0, 255, 0}));
  EXPECT_EQ(ColourAt(mesh, *colours, {0.1, 0.1, 0}), (Rgb{0, 0, 255}));
  EXPECT_EQ(ColourAt(mesh, *colours, {0, 0.1, 0}), (Rgb{10, 20, 30}));
}

TEST(FileVerticesTest, ObjVertexColoursAreReadFromZeroToOne) {
  const TriangleMesh mesh = Imported(kColouredObj, "obj", 1.0);
  auto colours = VertexColours(kColouredObj, "obj", 1.0, mesh);
  ASSERT_THAT(colours, IsOk());
  ASSERT_EQ(colours->size(), 4u);
  EXPECT_EQ(ColourAt(mesh, *colours, {1, 1, 0}), (Rgb{0, 0, 255}));
  EXPECT_EQ(ColourAt(mesh, *colours, {0, 1, 0}), (Rgb{128, 128, 128}));
}

TEST(FileVerticesTest, AFileWithoutColoursOrOfAnotherFormatHasNone) {
  constexpr char kPlainObj[] = "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n";
  const TriangleMesh mesh = Imported(kPlainObj, "obj", 1.0);
  auto none = VertexColours(kPlainObj, "obj", 1.0, mesh);
  ASSERT_THAT(none, IsOk());
  EXPECT_TRUE(none->empty());
  auto stl = VertexColours("solid x\nendsolid x\n", "stl", 1.0, mesh);
  ASSERT_THAT(stl, IsOk());
  EXPECT_TRUE(stl->empty());
}

TEST(FileVerticesTest, AVertexWithNoFileVertexAtItsPlaceIsAnError) {
  const TriangleMesh mesh = Imported(kColouredObj, "obj", 1.0);
  // The file read at another scale than the mesh was imported at.
  auto colours = VertexColours(kColouredObj, "obj", 2.0, mesh);
  EXPECT_EQ(colours.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(colours.status().message()),
              ::testing::HasSubstr("has no vertex of the file's vertex list at its place"));
}

}  // namespace
}  // namespace afford
