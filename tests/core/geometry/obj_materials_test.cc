#include "core/geometry/obj_materials.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <map>
#include <opencv2/imgcodecs.hpp>

#include "core/geometry/mesh_colours.h"
#include "core/geometry/mesh_io.h"
#include "tests/testing/status_matchers.h"

namespace afford {
namespace {

using ::afford::testing::IsOk;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

// A PNG of `width` x 1 texels, left to right.
std::string PngRow(const std::vector<Rgb>& texels) {
  cv::Mat image(1, static_cast<int>(texels.size()), CV_8UC3);
  for (size_t x = 0; x < texels.size(); ++x)
    image.at<cv::Vec3b>(0, static_cast<int>(x)) = cv::Vec3b(texels[x].b, texels[x].g, texels[x].r);
  std::vector<uchar> png;
  cv::imencode(".png", image, png);
  return std::string(png.begin(), png.end());
}

// Side files by name, as a folder beside the OBJ would hold them.
ObjSideFileReader Folder(std::map<std::string, std::string> files) {
  return [files = std::move(files)](const std::string& path) -> std::optional<std::string> {
    auto it = files.find(path);
    if (it == files.end()) return std::nullopt;
    return it->second;
  };
}

// A unit square in two triangles, its left edge at u = 0 and its right edge at u = 1.
constexpr char kTexturedSquare[] =
    "mtllib square.mtl\n"
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
    "vt 0.1 0.5\nvt 0.9 0.5\n"
    "usemtl painted\n"
    "f 1/1 2/2 3/2\nf 1/1 3/2 4/1\n";

constexpr Rgb kRed{200, 40, 40}, kBlue{40, 60, 200};

TEST(ObjMaterialsTest, EachVertexTakesItsTexelTimesTheDiffuseColour) {
  const auto baked = BakeObjMaterialColours(
      kTexturedSquare,
      Folder({{"square.mtl", "newmtl painted\nKd 1 1 1\nmap_Kd -s 1 1 1 textures\\row.png\n"},
              {"textures/row.png", PngRow({kRed, kBlue})}}));
  ASSERT_THAT(baked, IsOk());
  ASSERT_TRUE(baked->has_value());
  EXPECT_EQ((*baked)->coloured_vertices, 4);
  EXPECT_THAT((*baked)->files, ElementsAre("square.mtl", "textures/row.png"));
  EXPECT_EQ((*baked)->obj,
            "# mtllib square.mtl  (its colours are baked into the vertices)\n"
            "v 0 0 0 0.7843 0.1569 0.1569\nv 1 0 0 0.1569 0.2353 0.7843\n"
            "v 1 1 0 0.1569 0.2353 0.7843\nv 0 1 0 0.7843 0.1569 0.1569\n"
            "vt 0.1 0.5\nvt 0.9 0.5\n"
            "usemtl painted\n"
            "f 1/1 2/2 3/2\nf 1/1 3/2 4/1\n");
}

TEST(ObjMaterialsTest, TheServiceReadsTheBakedColoursOfItsMesh) {
  const auto baked = BakeObjMaterialColours(
      kTexturedSquare, Folder({{"square.mtl", "newmtl painted\nKd 0.5 0.5 0.5\nmap_Kd row.png\n"},
                               {"row.png", PngRow({kRed, kBlue})}}));
  ASSERT_THAT(baked, IsOk());
  ASSERT_TRUE(baked->has_value());
  MeshImportOptions import;
  import.format = "obj";
  auto mesh = ImportMesh((*baked)->obj, import);
  ASSERT_THAT(mesh, IsOk());
  auto colours = VertexColours((*baked)->obj, "obj", 1.0, mesh->mesh);
  ASSERT_THAT(colours, IsOk());
  ASSERT_EQ(colours->size(), mesh->mesh.vertices.size());
  for (size_t v = 0; v < colours->size(); ++v) {
    // Kd 0.5 halves the texel; the left vertices are red, the right ones blue.
    const Rgb expected = mesh->mesh.vertices[v].x() < 0.5 ? Rgb{100, 20, 20} : Rgb{20, 30, 100};
    EXPECT_EQ((*colours)[v], expected) << v;
  }
}

TEST(ObjMaterialsTest, AVertexOfFacesOfTwoMaterialsTakesTheirMean) {
  const auto baked = BakeObjMaterialColours(
      "mtllib two.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
      "usemtl red\nf 1 2 3\nusemtl blue\nf 1 3 4\n",
      Folder({{"two.mtl", "newmtl red\nKd 1 0 0\n\nnewmtl blue\nKd 0 0 1\n"}}));
  ASSERT_THAT(baked, IsOk());
  ASSERT_TRUE(baked->has_value());
  EXPECT_THAT((*baked)->obj, HasSubstr("v 0 0 0 0.5000 0.0000 0.5000\n"
                                       "v 1 0 0 1.0000 0.0000 0.0000\n"
                                       "v 1 1 0 0.5000 0.0000 0.5000\n"
                                       "v 0 1 0 0.0000 0.0000 1.0000\n"));
}

TEST(ObjMaterialsTest, NothingIsBakedWithoutALibraryOrWhereTheVerticesHaveColours) {
  const auto plain = BakeObjMaterialColours("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", Folder({}));
  ASSERT_THAT(plain, IsOk());
  EXPECT_FALSE(plain->has_value());
  const auto coloured = BakeObjMaterialColours(
      "mtllib a.mtl\nv 0 0 0 1 0 0\nv 1 0 0 1 0 0\nv 0 1 0 1 0 0\nusemtl a\nf 1 2 3\n", Folder({}));
  ASSERT_THAT(coloured, IsOk());
  EXPECT_FALSE(coloured->has_value());
}

TEST(ObjMaterialsTest, WhatCannotBeBakedIsSaid) {
  auto message = [](const std::string& obj, std::map<std::string, std::string> files) {
    const auto baked = BakeObjMaterialColours(obj, Folder(std::move(files)));
    return baked.ok() ? std::string("baked") : std::string(baked.status().message());
  };
  EXPECT_EQ(message(kTexturedSquare, {}), "the OBJ's material library 'square.mtl' cannot be read");
  EXPECT_EQ(message(kTexturedSquare, {{"square.mtl", "newmtl painted\nmap_Kd row.png\n"}}),
            "the texture 'row.png' (map_Kd) cannot be read");
  EXPECT_EQ(message(kTexturedSquare, {{"square.mtl", "newmtl painted\nmap_Kd row.png\n"},
                                      {"row.png", "not an image"}}),
            "the texture 'row.png' is not a PNG or JPEG image of at most 8192 px a side");
  EXPECT_EQ(message(kTexturedSquare, {{"square.mtl", "newmtl other\nKd 1 0 0\n"}}),
            "the OBJ uses the material 'painted', which no library defines");
  EXPECT_EQ(message("mtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\n"
                    "usemtl a\nf 2 4 3\n",
                    {{"a.mtl", "newmtl a\nKd 1 0 0\n"}}),
            "1 of the OBJ's 2 faces have no colour from a material (none is in use there, or it "
            "has neither Kd nor map_Kd, or its texture has no coordinates on the face)");
}

// A glass's material colour is not what a camera sees of it; an opaque material's `d 1` or
// `Tr 0` is baked as usual.
TEST(ObjMaterialsTest, ATransparentMaterialHasNoColourToBake) {
  const std::string triangle = "mtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n";
  auto message = [&](const std::string& library) {
    const auto baked = BakeObjMaterialColours(triangle, Folder({{"a.mtl", library}}));
    return baked.ok() ? std::string("baked") : std::string(baked.status().message());
  };
  const std::string refused =
      "the OBJ's material 'a' is transparent (opacity 0.2): a camera sees what is behind it, not "
      "the material's colour";
  EXPECT_EQ(message("newmtl a\nKd 0.48 0.64 0.64\nd 0.2\n"), refused);
  EXPECT_EQ(message("newmtl a\nKd 0.48 0.64 0.64\nTr 0.8\n"), refused);
  EXPECT_EQ(message("newmtl a\nKd 0.48 0.64 0.64\nd -halo 0.2\n"), refused);
  EXPECT_EQ(message("newmtl a\nKd 1 0 0\nd 1.000000\n"), "baked");
  EXPECT_EQ(message("newmtl a\nKd 1 0 0\nTr 0.0000\n"), "baked");
  EXPECT_EQ(message("newmtl a\nKd 1 0 0\nd 0.97\n"), "baked");
}

}  // namespace
}  // namespace afford
