#include "core/geometry/mesh_colours.h"

#include <assimp/material.h>
#include <assimp/scene.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <assimp/Exporter.hpp>
#include <cstring>
#include <functional>
#include <opencv2/imgcodecs.hpp>

#include "core/geometry/mesh_io.h"
#include "core/geometry/primitives.h"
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
    if ((mesh.vertices[v] - at).norm() < 1e-6) return colours[v];
  }
  ADD_FAILURE() << "no vertex at " << at.transpose();
  return {};
}

TEST(MeshColoursTest, PlyColoursFollowTheWeldedVertices) {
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

TEST(MeshColoursTest, ObjVertexColoursAreReadFromZeroToOne) {
  const TriangleMesh mesh = Imported(kColouredObj, "obj", 1.0);
  auto colours = VertexColours(kColouredObj, "obj", 1.0, mesh);
  ASSERT_THAT(colours, IsOk());
  ASSERT_EQ(colours->size(), 4u);
  EXPECT_EQ(ColourAt(mesh, *colours, {1, 1, 0}), (Rgb{0, 0, 255}));
  EXPECT_EQ(ColourAt(mesh, *colours, {0, 1, 0}), (Rgb{128, 128, 128}));
}

TEST(MeshColoursTest, AFileWithoutColoursOrOfAnotherFormatHasNone) {
  constexpr char kPlainObj[] = "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n";
  const TriangleMesh mesh = Imported(kPlainObj, "obj", 1.0);
  auto none = VertexColours(kPlainObj, "obj", 1.0, mesh);
  ASSERT_THAT(none, IsOk());
  EXPECT_TRUE(none->empty());
  auto stl = VertexColours("solid x\nendsolid x\n", "stl", 1.0, mesh);
  ASSERT_THAT(stl, IsOk());
  EXPECT_TRUE(stl->empty());
}

TEST(MeshColoursTest, AVertexWithNoFileVertexAtItsPlaceIsAnError) {
  const TriangleMesh mesh = Imported(kColouredObj, "obj", 1.0);
  // The file read at another scale than the mesh was imported at.
  auto colours = VertexColours(kColouredObj, "obj", 2.0, mesh);
  EXPECT_EQ(colours.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(colours.status().message()),
              ::testing::HasSubstr("has no vertex of the file's vertex list at its place"));
}

// A GLB of a 10 cm square (two triangles), its corners at texture coordinates (0,0), (1,0),
// (1,1), (0,1), as assimp's glTF exporter writes `scene`'s first mesh after `dress` adds colours.
std::string SquareGlb(const std::function<void(aiScene&, aiMesh&, aiMaterial&)>& dress) {
  aiScene scene;
  scene.mRootNode = new aiNode();
  scene.mMaterials = new aiMaterial* [1] { new aiMaterial() };
  scene.mNumMaterials = 1;
  aiString name("paint");
  scene.mMaterials[0]->AddProperty(&name, AI_MATKEY_NAME);
  scene.mMeshes = new aiMesh* [1] { new aiMesh() };
  scene.mNumMeshes = 1;
  scene.mRootNode->mMeshes = new unsigned[1]{0};
  scene.mRootNode->mNumMeshes = 1;
  aiMesh& mesh = *scene.mMeshes[0];
  mesh.mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  mesh.mNumVertices = 4;
  mesh.mVertices = new aiVector3D[4]{{0, 0, 0}, {0.1f, 0, 0}, {0.1f, 0.1f, 0}, {0, 0.1f, 0}};
  mesh.mTextureCoords[0] = new aiVector3D[4]{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  mesh.mNumUVComponents[0] = 2;
  mesh.mNumFaces = 2;
  mesh.mFaces = new aiFace[2];
  const unsigned corners[2][3] = {{0, 1, 2}, {0, 2, 3}};
  for (int f = 0; f < 2; ++f) {
    mesh.mFaces[f].mNumIndices = 3;
    mesh.mFaces[f].mIndices = new unsigned[3]{corners[f][0], corners[f][1], corners[f][2]};
  }
  dress(scene, mesh, *scene.mMaterials[0]);
  Assimp::Exporter exporter;
  const aiExportDataBlob* blob = exporter.ExportToBlob(&scene, "glb2");
  EXPECT_NE(blob, nullptr) << exporter.GetErrorString();
  return blob ? std::string(static_cast<const char*>(blob->data), blob->size) : std::string();
}

std::vector<Rgb> GlbColours(const std::string& glb, TriangleMesh* mesh) {
  *mesh = Imported(glb, "glb", 1.0);
  auto colours = VertexColours(glb, "glb", 1.0, *mesh);
  EXPECT_THAT(colours, IsOk());
  return colours.ok() ? *colours : std::vector<Rgb>{};
}

TEST(MeshColoursTest, GlbVertexColoursAreRead) {
  const std::string glb = SquareGlb([](aiScene&, aiMesh& mesh, aiMaterial&) {
    mesh.mColors[0] = new aiColor4D[4]{{1, 0, 0, 1}, {0, 1, 0, 1}, {0, 0, 1, 1}, {1, 1, 1, 1}};
  });
  TriangleMesh mesh;
  const std::vector<Rgb> colours = GlbColours(glb, &mesh);
  ASSERT_EQ(colours.size(), 4u);
  EXPECT_EQ(ColourAt(mesh, colours, {0.1, 0, 0}), (Rgb{0, 255, 0}));
  EXPECT_EQ(ColourAt(mesh, colours, {0.1, 0.1, 0}), (Rgb{0, 0, 255}));
}

TEST(MeshColoursTest, AGlbBaseColourTextureIsSampledAtEachVertex) {
  // 2 x 2 texels, rows from the top: red, green / blue, white. assimp's v points up, so the
  // corner at (0, 0) samples the bottom-left texel (blue) and (1, 1) the top-right (green).
  cv::Mat texels(2, 2, CV_8UC3);
  texels.at<cv::Vec3b>(0, 0) = {0, 0, 255};
  texels.at<cv::Vec3b>(0, 1) = {0, 255, 0};
  texels.at<cv::Vec3b>(1, 0) = {255, 0, 0};
  texels.at<cv::Vec3b>(1, 1) = {255, 255, 255};
  std::vector<uchar> png;
  ASSERT_TRUE(cv::imencode(".png", texels, png));
  const std::string glb = SquareGlb([&](aiScene& scene, aiMesh&, aiMaterial& material) {
    auto* texture = new aiTexture();
    texture->mWidth = static_cast<unsigned>(png.size());
    texture->mHeight = 0;
    std::strcpy(texture->achFormatHint, "png");
    texture->pcData = reinterpret_cast<aiTexel*>(new char[png.size()]);
    std::memcpy(texture->pcData, png.data(), png.size());
    scene.mTextures = new aiTexture* [1] { texture };
    scene.mNumTextures = 1;
    aiString path("*0");
    material.AddProperty(&path, AI_MATKEY_TEXTURE(aiTextureType_DIFFUSE, 0));
  });
  TriangleMesh mesh;
  const std::vector<Rgb> colours = GlbColours(glb, &mesh);
  ASSERT_EQ(colours.size(), 4u);
  EXPECT_EQ(ColourAt(mesh, colours, {0, 0, 0}), (Rgb{0, 0, 255}));
  EXPECT_EQ(ColourAt(mesh, colours, {0.1, 0.1, 0}), (Rgb{0, 255, 0}));
  EXPECT_EQ(ColourAt(mesh, colours, {0, 0.1, 0}), (Rgb{255, 0, 0}));
}

TEST(MeshColoursTest, AGlbMaterialColourAloneColoursItsMesh) {
  const std::string glb = SquareGlb([](aiScene&, aiMesh&, aiMaterial& material) {
    const aiColor4D orange(1.0f, 0.5f, 0.0f, 1.0f);
    material.AddProperty(&orange, 1, AI_MATKEY_COLOR_DIFFUSE);
  });
  TriangleMesh mesh;
  const std::vector<Rgb> colours = GlbColours(glb, &mesh);
  ASSERT_EQ(colours.size(), 4u);
  for (const Rgb& c : colours) EXPECT_EQ(c, (Rgb{255, 128, 0}));
}

TEST(MeshColoursTest, AGlbWithTheDefaultWhiteMaterialSaysNothingOfColour) {
  TriangleMesh mesh;
  EXPECT_TRUE(GlbColours(SquareGlb([](aiScene&, aiMesh&, aiMaterial&) {}), &mesh).empty());
}

}  // namespace
}  // namespace afford
