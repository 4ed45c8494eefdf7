#include "core/affordance/pose_descriptors.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "core/geometry/mass_properties.h"
#include "core/geometry/primitives.h"
#include "sim/demo_models.h"

namespace afford {
namespace {

// 4 binomial standard errors of a share near 0.5 with 20k samples, rounded up.
constexpr double kShareTolerance = 0.015;

Eigen::Vector3d CentreOf(const TriangleMesh& mesh) {
  return ComputeMassProperties(mesh).center_of_mass;
}

std::vector<float> Describe(const TriangleMesh& mesh, PoseDescriptor d,
                            const PoseDescriptorOptions& options = {}) {
  auto out =
      ComputePoseDescriptors(mesh, CentreOf(mesh), Eigen::Matrix4d::Identity(), {d}, options);
  EXPECT_TRUE(out.ok()) << out.status();
  if (!out.ok()) return {};
  EXPECT_EQ(static_cast<int>((*out)[0].size()), PoseDescriptorSize(d, options));
  return (*out)[0];
}

// Area of the faces whose normal has this z component (within 1e-9).
double AreaWithNormalZ(const TriangleMesh& mesh, double z) {
  double area = 0;
  for (int f = 0; f < static_cast<int>(mesh.faces.size()); ++f) {
    if (std::abs(mesh.FaceNormal(f).z() - z) < 1e-9) area += mesh.FaceArea(f);
  }
  return area;
}

double TotalArea(const TriangleMesh& mesh) {
  double area = 0;
  for (int f = 0; f < static_cast<int>(mesh.faces.size()); ++f) area += mesh.FaceArea(f);
  return area;
}

// An open hemispherical shell (a bowl) resting on its pole at the origin, rim at z = R,
// normals pointing away from the sphere's centre (0, 0, R).
TriangleMesh MakeHemisphereShell(double radius, int rings, int segments) {
  TriangleMesh mesh;
  mesh.vertices.emplace_back(0, 0, 0);
  for (int i = 1; i <= rings; ++i) {
    // Rings evenly spaced in height: every band has the same area (Archimedes), and the
    // facets' normals step evenly in z, so histogram bins meet whole bands.
    const double polar = std::acos(1.0 - static_cast<double>(i) / rings);
    for (int j = 0; j < segments; ++j) {
      const double az = 2 * M_PI * j / segments;
      mesh.vertices.emplace_back(radius * std::sin(polar) * std::cos(az),
                                 radius * std::sin(polar) * std::sin(az),
                                 radius - radius * std::cos(polar));
    }
  }
  auto at = [segments](int ring, int j) { return 1 + (ring - 1) * segments + j % segments; };
  for (int j = 0; j < segments; ++j) mesh.faces.emplace_back(0, at(1, j), at(1, j + 1));
  for (int i = 1; i < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      mesh.faces.emplace_back(at(i, j), at(i + 1, j), at(i + 1, j + 1));
      mesh.faces.emplace_back(at(i, j), at(i + 1, j + 1), at(i, j + 1));
    }
  }
  const Eigen::Vector3d centre(0, 0, radius);
  for (int f = 0; f < static_cast<int>(mesh.faces.size()); ++f) {
    const Eigen::Vector3i& face = mesh.faces[f];
    const Eigen::Vector3d mid =
        (mesh.vertices[face[0]] + mesh.vertices[face[1]] + mesh.vertices[face[2]]) / 3;
    if (mesh.FaceNormal(f).dot(mid - centre) < 0) std::swap(mesh.faces[f][1], mesh.faces[f][2]);
  }
  return mesh;
}

TEST(PoseDescriptorTest, NamesAndSizesFollowThePaper) {
  const PoseDescriptorOptions o;
  EXPECT_EQ(PoseDescriptorSize(PoseDescriptor::kSee, o), 320);
  EXPECT_EQ(PoseDescriptorSize(PoseDescriptor::kNds3, o), 135);
  EXPECT_EQ(PoseDescriptorSize(PoseDescriptor::kNds5, o), 225);
  EXPECT_EQ(PoseDescriptorSize(PoseDescriptor::kShot, o), 352);
  EXPECT_EQ(PoseDescriptorSize(PoseDescriptor::kSpin, o), 32 * 64);
  EXPECT_EQ(PoseDescriptorSize(PoseDescriptor::kPfh, o), 225);
  EXPECT_EQ(PoseDescriptorSize(PoseDescriptor::kGeometry, o), 16);
  for (PoseDescriptor d : kAllPoseDescriptors) {
    auto parsed = ParsePoseDescriptor(PoseDescriptorName(d));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, d);
  }
  EXPECT_EQ(ParsePoseDescriptor("vfh").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(SphericalExtentDirections(2).size(), 320u);
}

TEST(PoseDescriptorTest, ParamsKeyChangesWithEveryParameter) {
  PoseDescriptorOptions a;
  PoseDescriptorOptions b = a;
  b.seed = 2;
  PoseDescriptorOptions c = a;
  c.spin_radial_bins = 16;
  EXPECT_NE(PoseDescriptorParamsKey(PoseDescriptor::kNds3, a),
            PoseDescriptorParamsKey(PoseDescriptor::kNds3, b));
  EXPECT_NE(PoseDescriptorParamsKey(PoseDescriptor::kSpin, a),
            PoseDescriptorParamsKey(PoseDescriptor::kSpin, c));
  EXPECT_NE(PoseDescriptorParamsKey(PoseDescriptor::kNds3, a),
            PoseDescriptorParamsKey(PoseDescriptor::kNds5, a));
  PoseDescriptorOptions d = a;
  d.canonical_up = Eigen::Vector3d::UnitY();
  EXPECT_NE(PoseDescriptorParamsKey(PoseDescriptor::kEvidence, a),
            PoseDescriptorParamsKey(PoseDescriptor::kEvidence, d));
  EXPECT_EQ(PoseDescriptorParamsKey(PoseDescriptor::kNds3, a),
            PoseDescriptorParamsKey(PoseDescriptor::kNds3, d));  // only the evidence reads it
}

// The evidence descriptor ends with the posture: the pose's up against the model's declared
// up, and the centre of mass's height (its logarithm against 10 cm).
TEST(PoseDescriptorTest, EvidenceEndsWithThePostureAgainstTheDeclaredUp) {
  const TriangleMesh box = MakeBox({-0.1, -0.1, 0}, {0.1, 0.1, 0.4});  // centre 0.2 m up
  auto posture = [&](const Eigen::Vector3d& canonical_up) {
    PoseDescriptorOptions options;
    options.canonical_up = canonical_up;
    const std::vector<float> v = Describe(box, PoseDescriptor::kEvidence, options);
    return std::make_pair(v[v.size() - 2], v[v.size() - 1]);
  };
  EXPECT_FLOAT_EQ(posture(Eigen::Vector3d::UnitZ()).first, 1);  // standing as declared
  EXPECT_FLOAT_EQ(posture(-Eigen::Vector3d::UnitZ()).first, -1);
  EXPECT_NEAR(posture(Eigen::Vector3d::UnitY()).first, 0, 1e-6);  // on its side
  EXPECT_NEAR(posture(Eigen::Vector3d::UnitZ()).second, std::log(2.0), 1e-5);
  EXPECT_EQ(PoseDescriptorSize(PoseDescriptor::kEvidence, {}), kEvidenceFeatureCount);
}

// SEE of a box resting on a face: from the centre of the bottom face, each ray leaves the box
// through whichever wall it meets first; rays into the table meet nothing.
TEST(SphericalExtentTest, BoxIsTheDistanceToTheFirstWall) {
  const double a = 0.4, b = 0.2, c = 0.3;
  const TriangleMesh box = MakeBox({-a / 2, -b / 2, 0}, {a / 2, b / 2, c});
  const std::vector<float> see = Describe(box, PoseDescriptor::kSee);
  const std::vector<Eigen::Vector3d> dirs = SphericalExtentDirections(2);
  int checked = 0;
  for (size_t k = 0; k < dirs.size(); ++k) {
    const Eigen::Vector3d& d = dirs[k];
    if (std::abs(d.z()) < 1e-6) continue;  // grazing the table: either answer is right
    double expected = 0;
    if (d.z() > 0) {
      expected = c / d.z();
      if (std::abs(d.x()) > 0) expected = std::min(expected, a / 2 / std::abs(d.x()));
      if (std::abs(d.y()) > 0) expected = std::min(expected, b / 2 / std::abs(d.y()));
    }
    EXPECT_NEAR(see[k], expected, 1e-6) << "direction " << d.transpose();
    ++checked;
  }
  EXPECT_GT(checked, 300);
}

TEST(SphericalExtentTest, CylinderMatchesClosedFormWithinFaceting) {
  const double r = 0.1, h = 0.25;
  const int segments = 256;
  const std::vector<float> see = Describe(MakeCylinder(r, h, segments), PoseDescriptor::kSee);
  const std::vector<Eigen::Vector3d> dirs = SphericalExtentDirections(2);
  const double facet_gap = r * (1 - std::cos(M_PI / segments));
  for (size_t k = 0; k < dirs.size(); ++k) {
    const Eigen::Vector3d& d = dirs[k];
    if (std::abs(d.z()) < 1e-6) continue;
    double expected = 0;
    if (d.z() > 0) {
      expected = h / d.z();
      const double planar = d.head<2>().norm();
      if (planar > 0) expected = std::min(expected, r / planar);
    }
    const double tolerance = 1e-6 + facet_gap / std::max(d.head<2>().norm(), 1e-3);
    EXPECT_NEAR(see[k], expected, tolerance) << "direction " << d.transpose();
  }
}

// NDS3 of an upright box: the bottom face in the lowest slab at dot = -1, the top in the
// highest at +1, the walls (dot = 0) spread evenly over the three slabs.
TEST(NormalDistributionsTest, BoxPutsEachFaceInItsSlabAndBin) {
  const double a = 0.4, b = 0.2, c = 0.3;
  const TriangleMesh box = MakeBox({-a / 2, -b / 2, 0}, {a / 2, b / 2, c});
  const std::vector<float> nds = Describe(box, PoseDescriptor::kNds3);
  const double total = 2 * a * b + 2 * (a + b) * c;
  const int bins = 45;
  std::vector<double> expected(3 * bins, 0.0);
  expected[0 * bins + 0] = a * b / total;
  expected[2 * bins + 44] = a * b / total;
  for (int slab = 0; slab < 3; ++slab) expected[slab * bins + 22] = 2 * (a + b) * c / total / 3;
  for (int i = 0; i < 3 * bins; ++i) {
    EXPECT_NEAR(nds[i], expected[i], expected[i] == 0 ? 1e-9 : kShareTolerance) << "bin " << i;
  }
}

// A hemispherical bowl: by Archimedes' hat-box theorem area is uniform in height, and the
// outward normal's z is (z - R) / R, so slab k of n holds a third of the samples, all with
// dot in [k/3 - 1, (k+1)/3 - 1], spread evenly.
TEST(NormalDistributionsTest, HemisphereBowlIsUniformPerSlab) {
  const double radius = 0.12;
  const TriangleMesh bowl = MakeHemisphereShell(radius, 90, 192);
  const std::vector<float> nds = Describe(bowl, PoseDescriptor::kNds3);
  const int bins = 45;
  for (int slab = 0; slab < 3; ++slab) {
    const double lo = slab / 3.0 - 1, hi = (slab + 1) / 3.0 - 1;
    double in_slab = 0, outside_range = 0;
    for (int bin = 0; bin < bins; ++bin) {
      const double v = nds[slab * bins + bin];
      in_slab += v;
      const double bin_lo = -1 + 2.0 * bin / bins, bin_hi = -1 + 2.0 * (bin + 1) / bins;
      // One bin of slack for the facets' normals.
      if (bin_hi < lo - 2.0 / bins || bin_lo > hi + 2.0 / bins) outside_range += v;
      if (bin_lo > lo + 2.0 / bins && bin_hi < hi - 2.0 / bins) {
        EXPECT_NEAR(v, (2.0 / bins) / 1.0, 0.01) << "slab " << slab << " bin " << bin;
      }
    }
    EXPECT_NEAR(in_slab, 1.0 / 3, kShareTolerance) << "slab " << slab;
    EXPECT_LT(outside_range, 1e-9) << "slab " << slab;
  }
}

// The PFH variant of an upright cylinder: every normal is perpendicular to v, so cos(alpha)
// is 0 everywhere; theta is pi/2 on the wall, 0 on the top and +-pi on the bottom.
TEST(PfhVariantTest, CylinderAnglesAreClosedForm) {
  const double r = 0.1, h = 0.3;
  const TriangleMesh cylinder = MakeCylinder(r, h, 256);
  const std::vector<float> pfh = Describe(cylinder, PoseDescriptor::kPfh);
  const int bins = 45;
  EXPECT_NEAR(pfh[0 * bins + 22], 1.0, 1e-6);  // cos(alpha) = 0
  const double total = TotalArea(cylinder);
  const double top = AreaWithNormalZ(cylinder, 1) / total;
  const double bottom = AreaWithNormalZ(cylinder, -1) / total;
  const double wall = 1 - top - bottom;
  EXPECT_NEAR(pfh[2 * bins + 33], wall, kShareTolerance);                        // theta = pi/2
  EXPECT_NEAR(pfh[2 * bins + 22], top, kShareTolerance);                         // theta = 0
  EXPECT_NEAR(pfh[2 * bins + 0] + pfh[2 * bins + 44], bottom, kShareTolerance);  // +-pi
  double sum = 0;
  for (int i = 0; i < 5; ++i) {
    for (int b = 0; b < bins; ++b) sum += pfh[i * bins + b];
  }
  EXPECT_NEAR(sum, 5.0, 1e-4);  // five histograms of shares
}

// Spin image of an upright cylinder: the wall sits in the outermost radial column; of each
// cap, the ring beyond 31/32 of the radius joins it.
TEST(SpinImageTest, CylinderWallFillsTheOuterColumn) {
  const double r = 0.1, h = 0.3;
  const TriangleMesh cylinder = MakeCylinder(r, h, 256);
  const std::vector<float> spin = Describe(cylinder, PoseDescriptor::kSpin);
  const double total = TotalArea(cylinder);
  const double caps = (AreaWithNormalZ(cylinder, 1) + AreaWithNormalZ(cylinder, -1)) / total;
  const double expected = (1 - caps) + caps * (1 - std::pow(31.0 / 32, 2));
  double outer = 0;
  for (int row = 0; row < 64; ++row) outer += spin[row * 32 + 31];
  EXPECT_NEAR(outer, expected, kShareTolerance);
  // The wall spreads evenly over the 64 heights.
  EXPECT_NEAR(spin[20 * 32 + 31], (1 - caps) / 64, 0.004);
}

// Global SHOT of an upright cylinder: unit norm, no point below the plane, and the eight
// azimuth sectors alike.
TEST(ShotTest, CylinderIsSymmetricInAzimuth) {
  const std::vector<float> shot = Describe(MakeCylinder(0.1, 0.3, 256), PoseDescriptor::kShot);
  double norm = 0;
  for (float v : shot) norm += v * v;
  EXPECT_NEAR(norm, 1.0, 1e-5);
  const int cos_bins = 11;
  std::vector<double> sector(8, 0);
  for (int az = 0; az < 8; ++az) {
    for (int el = 0; el < 2; ++el) {
      for (int rad = 0; rad < 2; ++rad) {
        for (int cb = 0; cb < cos_bins; ++cb) {
          const float v = shot[((az * 2 + el) * 2 + rad) * cos_bins + cb];
          if (el == 0) {
            EXPECT_EQ(v, 0.0f);
          }
          sector[az] += v;
        }
      }
    }
  }
  for (int az = 1; az < 8; ++az) EXPECT_NEAR(sector[az], sector[0], 0.05 * sector[0]);
}

// The resting geometry of an upright a x b x c box, in closed form.
TEST(RestingGeometryTest, UprightBox) {
  const double a = 0.4, b = 0.2, c = 0.3;
  const TriangleMesh box = MakeBox({-a / 2, -b / 2, 0}, {a / 2, b / 2, c});
  const std::vector<float> g = Describe(box, PoseDescriptor::kGeometry);
  const double r = std::hypot(a / 2, b / 2), total = 2 * a * b + 2 * (a + b) * c;
  EXPECT_NEAR(g[0], std::atan2(b / 2, c / 2), 1e-6);  // tipping over the long edge
  EXPECT_NEAR(g[1], b / 2 / r, 1e-6);
  EXPECT_NEAR(g[2], 0.5, 1e-9);
  EXPECT_NEAR(g[3], a * b / (M_PI * r * r), 1e-6);
  EXPECT_NEAR(g[4], c / r, 1e-6);
  EXPECT_NEAR(g[5], std::log(c), 1e-6);
  EXPECT_NEAR(g[6], std::log(r), 1e-6);
  EXPECT_NEAR(g[7], b / a, 1e-6);  // the four bottom corners
  EXPECT_NEAR(g[9], a * b / total, kShareTolerance);
  EXPECT_NEAR(g[10], 1.0, 1e-6);  // the only up-facing area is the top
  EXPECT_NEAR(g[11], 0.0, 1e-9);
  // Turned by t about x (the long axis) through the centre of mass, the lowest corner drops
  // to c/2 cos t + b/2 sin t below it.
  for (int k = 0; k < 2; ++k) {
    const double t = (k == 0 ? 15.0 : 30.0) * M_PI / 180;
    EXPECT_NEAR(g[12 + k], (c / 2 * std::cos(t) + b / 2 * std::sin(t)) / (c / 2) - 1, 1e-6);
    EXPECT_NEAR(g[14 + k], (c / 2 * std::cos(t) + a / 2 * std::sin(t)) / (c / 2) - 1, 1e-6);
  }
}

// A cylinder lying on its side rolls: turning it about its axis barely lifts its centre.
TEST(RestingGeometryTest, LyingCylinderRolls) {
  const double r = 0.05, length = 0.3;
  TriangleMesh cylinder = MakeCylinder(r, length, 128);
  // Axis along x, resting on the plane, centre of mass above the origin.
  TransformMesh(cylinder, Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix(),
                Eigen::Vector3d(-length / 2, 0, r));
  const std::vector<float> g = Describe(cylinder, PoseDescriptor::kGeometry);
  EXPECT_LT(g[12], 0.01);  // about its axis
  EXPECT_LT(g[13], 0.01);
  EXPECT_GT(g[14], 0.5);  // end over end: lifts a lot
}

TEST(PoseDescriptorTest, DeterministicForASeedAndDifferentForAnother) {
  const TriangleMesh mug = MakeDemoModels()[3].mesh;
  ASSERT_EQ(MakeDemoModels()[3].name, "mug");
  const std::vector<PoseDescriptor> all(kAllPoseDescriptors.begin(), kAllPoseDescriptors.end());
  PoseDescriptorOptions options;
  auto first =
      ComputePoseDescriptors(mug, CentreOf(mug), Eigen::Matrix4d::Identity(), all, options);
  auto again =
      ComputePoseDescriptors(mug, CentreOf(mug), Eigen::Matrix4d::Identity(), all, options);
  options.seed = 7;
  auto other =
      ComputePoseDescriptors(mug, CentreOf(mug), Eigen::Matrix4d::Identity(), all, options);
  ASSERT_TRUE(first.ok() && again.ok() && other.ok());
  EXPECT_EQ(*first, *again);
  EXPECT_NE((*first)[1], (*other)[1]);  // NDS3 depends on the samples
}

// The pose matters: a box standing on its small face is not the box lying down.
TEST(PoseDescriptorTest, DependsOnThePose) {
  const TriangleMesh box = MakeBox({-0.2, -0.05, 0}, {0.2, 0.05, 0.1});
  Eigen::Matrix4d standing = Eigen::Matrix4d::Identity();
  standing.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  standing.topRightCorner<3, 1>() = Eigen::Vector3d(-0.05, 0, 0.2);  // new support at z = 0
  auto lying = ComputePoseDescriptors(box, CentreOf(box), Eigen::Matrix4d::Identity(),
                                      {PoseDescriptor::kNds3}, {});
  auto upright = ComputePoseDescriptors(box, CentreOf(box), standing, {PoseDescriptor::kNds3}, {});
  ASSERT_TRUE(lying.ok() && upright.ok());
  // Bottom-face share at dot -1: 0.4 x 0.1 lying, 0.1 x 0.1 standing.
  const double total = 2 * (0.4 * 0.1 + 0.4 * 0.1 + 0.1 * 0.1);
  EXPECT_NEAR((*lying)[0][0], 0.04 / total, kShareTolerance);
  EXPECT_NEAR((*upright)[0][0], 0.01 / total, kShareTolerance);
}

TEST(PoseDescriptorTest, RejectsAMeshWithoutArea) {
  TriangleMesh flat;
  flat.vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  flat.faces = {{0, 1, 2}};
  EXPECT_EQ(ComputePoseDescriptors(flat, Eigen::Vector3d::Zero(), Eigen::Matrix4d::Identity(),
                                   {PoseDescriptor::kSee}, {})
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace afford
