#include "core/geometry/mesh_io.h"

#include <assimp/scene.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <assimp/Exporter.hpp>

#include "core/geometry/mass_properties.h"
#include "core/geometry/primitives.h"
#include "core/stable_poses/model_analysis.h"
#include "sim/demo_models.h"
#include "tests/testing/status_matchers.h"

namespace afford {
namespace {

using ::afford::testing::IsOk;
using ::afford::testing::StatusIs;
using ::testing::HasSubstr;
using ::testing::Not;

constexpr char kCubeObj[] =
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
    "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";

MeshImportOptions Obj(double scale = 0.1) {
  MeshImportOptions o;
  o.format = "obj";
  o.scale_to_m = scale;
  return o;
}

TEST(MeshIoTest, ObjQuadsAreTriangulatedAndScaled) {
  auto mesh = ImportMesh(kCubeObj, Obj());
  ASSERT_THAT(mesh, IsOk());
  EXPECT_EQ(mesh->mesh.faces.size(), 12u);
  EXPECT_EQ(mesh->mesh.vertices.size(), 8u);
  EXPECT_NEAR(ComputeBoundingBox(mesh->mesh.vertices).Extent().x(), 0.1, 1e-12);
  const MassProperties mass = ComputeMassProperties(mesh->mesh);
  EXPECT_TRUE(mass.watertight);
  EXPECT_NEAR(mass.volume_m3, 1e-3, 1e-12);
  EXPECT_NEAR((mass.center_of_mass - Eigen::Vector3d(0.05, 0.05, 0.05)).norm(), 0, 1e-12);
  EXPECT_EQ(mass.center_of_mass_method, "solid");
}

TEST(MeshIoTest, PlyRoundTrip) {
  const TriangleMesh cylinder = MakeCylinder(0.05, 0.1, 32);
  MeshImportOptions o;
  o.format = "ply";
  auto mesh = ImportMesh(WritePlyBinary(cylinder), o);
  ASSERT_THAT(mesh, IsOk());
  EXPECT_EQ(mesh->mesh.faces.size(), cylinder.faces.size());
  EXPECT_EQ(mesh->mesh.vertices.size(), cylinder.vertices.size());
  EXPECT_TRUE(IsWatertight(mesh->mesh));
}

TEST(MeshIoTest, StlAndOffAreRead) {
  const std::string stl =
      "solid t\nfacet normal 0 0 -1\nouter loop\nvertex 0 0 0\nvertex 0 1 0\nvertex 1 0 0\n"
      "endloop\nendfacet\nfacet normal 0 -1 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
      "vertex 0 0 1\nendloop\nendfacet\nfacet normal -1 0 0\nouter loop\nvertex 0 0 0\n"
      "vertex 0 0 1\nvertex 0 1 0\nendloop\nendfacet\nfacet normal 1 1 1\nouter loop\n"
      "vertex 1 0 0\nvertex 0 1 0\nvertex 0 0 1\nendloop\nendfacet\nendsolid t\n";
  MeshImportOptions o;
  o.format = "stl";
  auto from_stl = ImportMesh(stl, o);
  ASSERT_THAT(from_stl, IsOk());
  EXPECT_EQ(from_stl->mesh.faces.size(), 4u);
  EXPECT_EQ(from_stl->mesh.vertices.size(), 4u);  // STL repeats corners: welded
  EXPECT_TRUE(IsWatertight(from_stl->mesh));

  const std::string off =
      "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  o.format = "off";
  auto from_off = ImportMesh(off, o);
  ASSERT_THAT(from_off, IsOk());
  EXPECT_EQ(from_off->mesh.faces.size(), 4u);
}

// A GLB written by assimp's own exporter, read back through ImportMesh.
TEST(MeshIoTest, GlbIsRead) {
  const TriangleMesh box = MakeBox({0, 0, 0}, {0.2, 0.1, 0.05});
  aiScene scene;
  scene.mRootNode = new aiNode();
  scene.mMaterials = new aiMaterial* [1] { new aiMaterial() };
  scene.mNumMaterials = 1;
  scene.mMeshes = new aiMesh* [1] { new aiMesh() };
  scene.mNumMeshes = 1;
  scene.mRootNode->mMeshes = new unsigned[1]{0};
  scene.mRootNode->mNumMeshes = 1;
  aiMesh* mesh = scene.mMeshes[0];
  mesh->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  mesh->mNumVertices = static_cast<unsigned>(box.vertices.size());
  mesh->mVertices = new aiVector3D[mesh->mNumVertices];
  for (unsigned i = 0; i < mesh->mNumVertices; ++i) {
    mesh->mVertices[i] = aiVector3D(box.vertices[i].x(), box.vertices[i].y(), box.vertices[i].z());
  }
  mesh->mNumFaces = static_cast<unsigned>(box.faces.size());
  mesh->mFaces = new aiFace[mesh->mNumFaces];
  for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
    mesh->mFaces[f].mNumIndices = 3;
    mesh->mFaces[f].mIndices = new unsigned[3];
    for (int c = 0; c < 3; ++c) mesh->mFaces[f].mIndices[c] = box.faces[f][c];
  }
  Assimp::Exporter exporter;
  const aiExportDataBlob* blob = exporter.ExportToBlob(&scene, "glb2");
  ASSERT_NE(blob, nullptr) << exporter.GetErrorString();
  MeshImportOptions o;
  o.format = "glb";
  auto read = ImportMesh(std::string(static_cast<const char*>(blob->data), blob->size), o);
  ASSERT_THAT(read, IsOk());
  EXPECT_EQ(read->mesh.faces.size(), 12u);
  EXPECT_TRUE(IsWatertight(read->mesh));
  EXPECT_NEAR(ComputeMassProperties(read->mesh).volume_m3, 0.001, 1e-9);
}

// Headers that made assimp's PLY reader loop forever (found by fuzzing): refused before it
// sees them, naming the line.
TEST(MeshIoTest, MangledPlyHeadersAreRefusedLineByLine) {
  const MeshImportOptions ply{"ply", 1.0};
  const std::string good_end = "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  const std::string start =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n";
  EXPECT_THAT(ImportMesh(start +
                             "proper\x86y float z\nelement face 1\nproperty list uchar int "
                             "vertex_indices\n" +
                             good_end,
                         ply),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "header line 'proper\x86y float z' is not a PLY header line"));
  EXPECT_THAT(ImportMesh(start +
                             "property float z\nelement face 1\nproperty list uchar "
                             "vertex_indices\n" +
                             good_end,
                         ply),
              StatusIs(absl::StatusCode::kInvalidArgument, "is not 'property TYPE NAME'"));
  EXPECT_THAT(ImportMesh(start + "property float z\nelement face 1\nprop" + good_end, ply),
              StatusIs(absl::StatusCode::kInvalidArgument, "have an 'end_header' line"));
  EXPECT_THAT(ImportMesh(start +
                             "property float z\nelement face 1\nproperty list uchar int "
                             "vertex_indices\n" +
                             good_end,
                         ply),
              IsOk());
}

// assimp falls back to reading by content: a file must be of the format it is sent as, or a
// PLY sent as glTF passes by the PLY checks (found by fuzzing: assimp's PLY reader hung).
TEST(MeshIoTest, AFileMustBeOfTheFormatItIsSentAs) {
  EXPECT_THAT(
      ImportMesh("ply\nformat ascii 1.0\nelement vertex 4\n", MeshImportOptions{"gltf", 1.0}),
      StatusIs(absl::StatusCode::kInvalidArgument,
               "the file is a ply file by its content but was sent as gltf"));
  EXPECT_THAT(ImportMesh("{\"asset\":{}}", MeshImportOptions{"obj", 1.0}),
              StatusIs(absl::StatusCode::kInvalidArgument, "is a gltf file by its content"));
  // A binary face of no corners (assimp's triangulation aborted the process on it).
  std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 2\n"
      "property list uchar int vertex_indices\nend_header\n";
  const float vertices[9] = {0, 0, 0, 0.1f, 0, 0, 0, 0.1f, 0};
  ply.append(reinterpret_cast<const char*>(vertices), sizeof vertices);
  const int32_t face[3] = {0, 1, 2};
  ply += '\x03';
  ply.append(reinterpret_cast<const char*>(face), sizeof face);
  ply += '\x00';
  EXPECT_THAT(ImportMesh(ply, MeshImportOptions{"ply", 1.0}),
              StatusIs(absl::StatusCode::kInvalidArgument, "face 1 has 0 corners"));
}

// OFF counts assimp loops on (found by fuzzing): not numbers, or more than the lines hold.
TEST(MeshIoTest, OffCountsMustBeNumbersTheFileCanHold) {
  const MeshImportOptions off{"off", 1.0};
  EXPECT_THAT(ImportMesh("OFF\n4 429496729\x0f\n0 0 0\n", off),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "is not 'VERTICES FACES [EDGES]' in whole numbers"));
  EXPECT_THAT(ImportMesh("OFF\n4 4000000000 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n", off),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "declares 4 vertices and 4000000000 faces, one line each, but has only 5"));
}

TEST(MeshIoTest, RejectsBadInputWithClearMessages) {
  EXPECT_THAT(ImportMesh("", Obj()), StatusIs(absl::StatusCode::kInvalidArgument, "empty"));
  MeshImportOptions xyz = Obj();
  xyz.format = "xyz";
  EXPECT_THAT(ImportMesh(kCubeObj, xyz),
              StatusIs(absl::StatusCode::kInvalidArgument, "accepted: obj, ply, stl, off"));
  EXPECT_THAT(ImportMesh("v 0 0 0\nv 1 0 0\nv 0 1 0\n", Obj()),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(ImportMesh("v 0 0 0\nv 1 0 0\nl 1 2\n", Obj()),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(ImportMesh("v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n", Obj()),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(ImportMesh("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", Obj()),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(
      ImportMesh("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", MeshImportOptions{"off", 1.0}),
      StatusIs(absl::StatusCode::kInvalidArgument, "index 7"));
  EXPECT_THAT(ImportMesh("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", Obj()),
              StatusIs(absl::StatusCode::kInvalidArgument, "zero area"));
  EXPECT_THAT(ImportMesh(kCubeObj, Obj(1000.0)),
              StatusIs(absl::StatusCode::kInvalidArgument, "m across"));
  EXPECT_THAT(ImportMesh(kCubeObj, Obj(1e-6)),
              StatusIs(absl::StatusCode::kInvalidArgument, "m across"));
  EXPECT_THAT(ImportMesh("this is not a mesh\x01\x02", MeshImportOptions{"ply", 1.0}),
              StatusIs(absl::StatusCode::kInvalidArgument, "could not parse"));
  // A PLY whose vertex count lies (3, with four vertex lines): the fourth vertex would be read
  // as a face of no corners. Said in the file's terms.
  const std::string lying_count =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 3\n3 0 2 3\n3 1 2 3\n";
  const absl::Status lying = ImportMesh(lying_count, MeshImportOptions{"ply", 1.0}).status();
  EXPECT_THAT(lying, StatusIs(absl::StatusCode::kInvalidArgument,
                              "face 0 has 0 corners; a face needs at least 3 (does the header's "
                              "vertex count match the file's vertices?)"));
  EXPECT_THAT(std::string(lying.message()), ::testing::Not(::testing::HasSubstr("aiMesh")));
}

// Input from anyone who can reach the port: refused in the service's words before the
// importer spends stack or memory on it.
TEST(MeshIoTest, HostileFilesAreRefusedBeforeTheImporterSeesThem) {
  // An ASCII value with a NUL byte in it: assimp's reader stopped there and its triangulation
  // aborted the process (found by fuzzing).
  std::string nul_value =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n3 0 1 2";
  nul_value += std::string("\xff\0\x03", 3) + "\n";
  EXPECT_THAT(ImportMesh(nul_value, MeshImportOptions{"ply", 1.0}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "could not parse ply file: face 0 holds '2\\xff\\x00\\x03', not a number"));
  // A PLY element whose name starts with digits: assimp reads them as its count (found by the
  // ASan fuzz replay: 96 GB asked for a 266-byte file).
  const std::string digits_name =
      "ply\nformat ascii 1.0\nelement 4294967295vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  EXPECT_THAT(ImportMesh(digits_name, MeshImportOptions{"ply", 1.0}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "header line 'element 4294967295vertex 3' is not 'element NAME COUNT'"));
  std::string bad_property = digits_name;
  bad_property.replace(bad_property.find("4294967295vertex"), 16, "vertex");
  bad_property.replace(bad_property.find("vertex_indices"), 14, "4294967295_indices");
  EXPECT_THAT(ImportMesh(bad_property, MeshImportOptions{"ply", 1.0}),
              StatusIs(absl::StatusCode::kInvalidArgument, "is not 'property TYPE NAME'"));
  // glTF JSON nesting 200,000 arrays deep (assimp's recursive parser overflows the stack).
  const std::string deep =
      "{\"asset\":" + std::string(200000, '[') + std::string(200000, ']') + "}";
  EXPECT_THAT(ImportMesh(deep, MeshImportOptions{"gltf", 1.0}),
              StatusIs(absl::StatusCode::kInvalidArgument, "nests deeper than 64 levels"));
  // Brackets inside strings do not count.
  const std::string quoted = "{\"asset\": \"" + std::string(1000, '[') + "\"}";
  const absl::StatusOr<ImportedMesh> shallow = ImportMesh(quoted, MeshImportOptions{"gltf", 1.0});
  ASSERT_FALSE(shallow.ok());  // no meshes in it
  EXPECT_THAT(std::string(shallow.status().message()), Not(HasSubstr("nests deeper")));
  // The same inside a binary glTF's JSON chunk, and a chunk that claims more than follows.
  auto glb = [](const std::string& json, uint32_t claimed) {
    std::string out = "glTF";
    const uint32_t version = 2, total = static_cast<uint32_t>(20 + json.size());
    out.append(reinterpret_cast<const char*>(&version), 4);
    out.append(reinterpret_cast<const char*>(&total), 4);
    out.append(reinterpret_cast<const char*>(&claimed), 4);
    out += "JSON" + json;
    return out;
  };
  EXPECT_THAT(
      ImportMesh(glb(deep, static_cast<uint32_t>(deep.size())), MeshImportOptions{"glb", 1.0}),
      StatusIs(absl::StatusCode::kInvalidArgument, "nests deeper than 64 levels"));
  EXPECT_THAT(ImportMesh(glb("{}", 1u << 30), MeshImportOptions{"glb", 1.0}),
              StatusIs(absl::StatusCode::kInvalidArgument, "1073741824 bytes announced"));
  // A flat JSON of 100,000 nodes, each the child of the one before (assimp walks the
  // hierarchy recursively), and node graphs that are not trees.
  auto nodes = [](const std::string& body) {
    return "{\"asset\":{\"version\":\"2.0\"},\"nodes\":[" + body + "]}";
  };
  std::string chain;
  for (int i = 0; i < 100000; ++i) chain += "{\"children\":[" + std::to_string(i + 1) + "]},";
  chain += "{}";
  EXPECT_THAT(
      ImportMesh(nodes(chain), MeshImportOptions{"gltf", 1.0}),
      StatusIs(absl::StatusCode::kInvalidArgument, "node hierarchy nests deeper than 256 levels"));
  EXPECT_THAT(
      ImportMesh(nodes("{\"children\":[1]},{\"children\":[0]}"), MeshImportOptions{"gltf", 1.0}),
      StatusIs(absl::StatusCode::kInvalidArgument, "node 0 is in a cycle"));
  EXPECT_THAT(ImportMesh(nodes("{\"children\":[1,2]},{\"children\":[2]},{}"),
                         MeshImportOptions{"gltf", 1.0}),
              StatusIs(absl::StatusCode::kInvalidArgument, "node 2 is reached twice"));
  // A 281-byte PLY header that claims 100 million vertices.
  const std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 100000000\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\nproperty list uchar int "
      "vertex_indices\nend_header\n" +
      std::string(64, '\0');
  EXPECT_THAT(ImportMesh(ply, MeshImportOptions{"ply", 1.0}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "declares 100000000 vertex elements, which need at least 1200000000 "
                       "bytes, but the file has 64 bytes after its header"));
  // assimp's name for a file read from memory does not reach the user.
  const absl::StatusOr<ImportedMesh> stl =
      ImportMesh("solid x\nfacet", MeshImportOptions{"stl", 1.0});
  ASSERT_FALSE(stl.ok());
  EXPECT_THAT(std::string(stl.status().message()), Not(HasSubstr("magic")));
}

// Two-index `f` records (lines, in exported furniture) are dropped as other tools drop them,
// and reported with the skipped primitives.
TEST(MeshIoTest, ObjLineFacesAreSkippedNotRefused) {
  const std::string obj = std::string(kCubeObj) + "f 1 7\nf\t2 8\nl 1 2\n";
  const absl::StatusOr<ImportedMesh> mesh = ImportMesh(obj, Obj());
  ASSERT_THAT(mesh.status(), IsOk());
  EXPECT_EQ(mesh->mesh.faces.size(), 12u);
  EXPECT_GE(mesh->skipped_primitives, 2);
  EXPECT_THAT(mesh->warnings, ::testing::Contains(HasSubstr("line or point primitives")));
}

TEST(MeshIoTest, DegenerateFacesAreDroppedAndReported) {
  std::string obj = kCubeObj;
  // A repeated corner, a triangle coincident with one of the cube's, and a line.
  obj += "f 1 1 2\nf 1 2 3\nl 1 2\n";
  auto mesh = ImportMesh(obj, Obj());
  ASSERT_THAT(mesh, IsOk());
  EXPECT_EQ(mesh->mesh.faces.size(), 12u);
  EXPECT_EQ(mesh->cleanup.dropped_degenerate_faces, 1);
  EXPECT_EQ(mesh->cleanup.dropped_duplicate_faces, 1);
  EXPECT_EQ(mesh->skipped_primitives, 1);
  EXPECT_THAT(mesh->warnings, ::testing::Contains(HasSubstr("degenerate")));
}

TEST(ModelAnalysisTest, FlatMeshHasZeroVolume) {
  const std::string flat = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
  ModelAnalysisOptions o;
  o.import = Obj();
  EXPECT_THAT(AnalyzeModel(flat, o), StatusIs(absl::StatusCode::kInvalidArgument, "zero volume"));
}

TEST(ModelAnalysisTest, OpenCupFallsBackToTheSurfaceCentroid) {
  // A box without its top face: open, so the centroid of the surface is used.
  std::string obj =
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
      "f 1 4 3 2\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
  ModelAnalysisOptions o;
  o.import = Obj();
  auto analysis = AnalyzeModel(obj, o);
  ASSERT_THAT(analysis, IsOk());
  EXPECT_FALSE(analysis->mass.watertight);
  EXPECT_EQ(analysis->mass.center_of_mass_method, "surface");
  // Five unit squares: the bottom at z=0, four walls with centroid z=0.5 -> 0.4 (scaled 0.04).
  EXPECT_NEAR(analysis->mass.center_of_mass.z(), 0.04, 1e-12);
  EXPECT_THAT(analysis->warnings, ::testing::Contains(HasSubstr("open")));
  EXPECT_EQ(analysis->stable.poses.size(), 6u);
}

TEST(ModelAnalysisTest, ParsesAxesUnitsAndHashes) {
  EXPECT_EQ(*ParseUpAxis("+Y"), Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(*ParseUpAxis("-z"), Eigen::Vector3d(0, 0, -1));
  EXPECT_THAT(ParseUpAxis("up"), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_DOUBLE_EQ(*ParseUnits("mm"), 0.001);
  EXPECT_THAT(ParseUnits("furlong"), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(ModelAnalysisTest, EveryDemoModelIsWatertightAndStandsUpright) {
  for (const DemoModel& demo : MakeDemoModels()) {
    ModelAnalysisOptions o;
    o.import.format = "ply";
    auto analysis = AnalyzeModel(WritePlyBinary(demo.mesh), o);
    ASSERT_THAT(analysis, IsOk()) << demo.name;
    EXPECT_TRUE(analysis->mass.watertight) << demo.name;
    if (demo.name == "ball") {
      EXPECT_GT(analysis->stable.poses.size(), 100u);  // a ball rests anywhere
      continue;
    }
    bool upright = false;
    for (const StablePose& pose : analysis->stable.poses) {
      upright |= pose.up.dot(Eigen::Vector3d::UnitZ()) > std::cos(2 * M_PI / 180);
    }
    EXPECT_TRUE(upright) << demo.name << " has no upright stable pose";
  }
}

}  // namespace
}  // namespace afford
