// An independent check of the stable-pose probabilities with a physics engine (Bullet): the
// convex hull is dropped from uniformly random orientations onto a plane, simulated until it
// rests, and the pose it rests in is compared with the predictions. The prediction is
// quasi-static (no momentum); the simulation has momentum, so agreement is statistical.

#include <btBulletDynamicsCommon.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "core/geometry/convex_hull.h"
#include "core/geometry/mass_properties.h"
#include "core/geometry/primitives.h"
#include "core/stable_poses/stable_poses.h"
#include "sim/demo_models.h"

namespace afford {
namespace {

struct DropStatistics {
  std::vector<double> predicted;  // per stable pose
  std::vector<double> observed;   // share of drops that rested in it
  int unsettled = 0;
};

DropStatistics DropMany(const TriangleMesh& mesh, int drops, unsigned seed) {
  const MassProperties mass = ComputeMassProperties(mesh);
  DropStatistics stats;
  const absl::StatusOr<ConvexHull> made = ComputeConvexHull(mesh.vertices);
  if (!made.ok()) {
    ADD_FAILURE() << made.status();
    return stats;
  }
  const ConvexHull& hull = *made;
  const StablePoseResult result = ComputeStablePoses(hull, mass.center_of_mass);
  for (const StablePose& p : result.poses) stats.predicted.push_back(p.probability);
  stats.observed.assign(result.poses.size(), 0.0);

  // The body's frame is centred on the centre of mass, as Bullet expects.
  btConvexHullShape shape;
  double radius = 0;
  for (const Eigen::Vector3d& v : hull.mesh.vertices) {
    const Eigen::Vector3d d = v - mass.center_of_mass;
    shape.addPoint(btVector3(d.x(), d.y(), d.z()), false);
    radius = std::max(radius, d.norm());
  }
  shape.recalcLocalAabb();
  shape.setMargin(0.0005f);
  btVector3 inertia;
  shape.calculateLocalInertia(1.0f, inertia);
  btStaticPlaneShape ground_shape(btVector3(0, 0, 1), 0);

  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  for (int i = 0; i < drops; ++i) {
    btDefaultCollisionConfiguration config;
    btCollisionDispatcher dispatcher(&config);
    btDbvtBroadphase broadphase;
    btSequentialImpulseConstraintSolver solver;
    btDiscreteDynamicsWorld world(&dispatcher, &broadphase, &solver, &config);
    world.setGravity(btVector3(0, 0, -9.81f));

    btRigidBody::btRigidBodyConstructionInfo ground_info(0, nullptr, &ground_shape);
    ground_info.m_friction = 0.8f;
    ground_info.m_restitution = 0.0f;
    btRigidBody ground(ground_info);
    world.addRigidBody(&ground);

    Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
    q.normalize();
    btTransform start;
    start.setRotation(btQuaternion(q.x(), q.y(), q.z(), q.w()));
    start.setOrigin(btVector3(0, 0, radius + 0.002));  // just above the plane: a gentle drop
    btDefaultMotionState motion(start);
    btRigidBody::btRigidBodyConstructionInfo info(1.0f, &motion, &shape, inertia);
    info.m_friction = 0.8f;
    info.m_restitution = 0.0f;
    info.m_linearDamping = 0.2f;
    info.m_angularDamping = 0.2f;
    btRigidBody body(info);
    world.addRigidBody(&body);

    bool settled = false;
    for (int step = 0; step < 240 * 6 && !settled; ++step) {
      world.stepSimulation(1.0f / 240, 1, 1.0f / 240);
      settled = step > 60 && body.getLinearVelocity().length() < 1e-3 &&
                body.getAngularVelocity().length() < 1e-2;
    }
    world.removeRigidBody(&body);
    world.removeRigidBody(&ground);
    if (!settled) {
      ++stats.unsettled;
      continue;
    }
    // The model direction that now points up, against each pose's `up`.
    const btQuaternion r = body.getWorldTransform().getRotation();
    const Eigen::Quaterniond rest(r.w(), r.x(), r.y(), r.z());
    const Eigen::Vector3d up_in_model = rest.conjugate() * Eigen::Vector3d::UnitZ();
    int best = 0;
    for (size_t p = 1; p < result.poses.size(); ++p) {
      if (result.poses[p].up.dot(up_in_model) > result.poses[best].up.dot(up_in_model)) best = p;
    }
    stats.observed[best] += 1.0;
  }
  const double settled_drops = drops - stats.unsettled;
  for (double& o : stats.observed) o /= settled_drops;
  return stats;
}

constexpr int kDrops = 2000;

// Within four standard errors of the binomial share, plus 0.01 for what momentum changes.
void ExpectEachPoseAgrees(const DropStatistics& s) {
  for (size_t i = 0; i < s.predicted.size(); ++i) {
    const double p = s.predicted[i];
    const double tolerance = 4 * std::sqrt(p * (1 - p) / kDrops) + 0.01;
    EXPECT_NEAR(s.observed[i], p, tolerance) << "pose " << i;
  }
}

// Poses whose predicted probabilities are clearly apart (by 0.05) are ordered the same way by
// the simulation. Momentum shifts shares towards the robust poses, so shares alone are not
// compared for shapes with poses of small tipping angle.
void ExpectOrderAgrees(const DropStatistics& s) {
  for (size_t i = 0; i < s.predicted.size(); ++i) {
    for (size_t j = 0; j < s.predicted.size(); ++j) {
      if (s.predicted[i] > s.predicted[j] + 0.05) {
        EXPECT_GT(s.observed[i], s.observed[j]) << "poses " << i << " and " << j;
      }
    }
  }
  EXPECT_LE(s.unsettled, kDrops / 100);
}

TEST(PhysicsDropTest, BoxLandingFrequenciesMatchThePrediction) {
  const DropStatistics s = DropMany(MakeBox({0, 0, 0}, {0.3, 0.2, 0.1}), kDrops, 3);
  ASSERT_EQ(s.predicted.size(), 6u);
  ExpectEachPoseAgrees(s);
  ExpectOrderAgrees(s);
}

TEST(PhysicsDropTest, TetrahedronLandsOnEachFaceEquallyOften) {
  const DropStatistics s = DropMany(MakeRegularTetrahedron(0.1), kDrops, 5);
  ASSERT_EQ(s.predicted.size(), 4u);
  ExpectEachPoseAgrees(s);
}

TEST(PhysicsDropTest, TopplingShapesRankTheirPosesAsPredicted) {
  std::vector<Eigen::Vector3d> prism_points;  // the obtuse prism of stable_poses_test
  for (double z : {0.0, 0.2}) {
    prism_points.emplace_back(0, 0, z);
    prism_points.emplace_back(0.2, 0, z);
    prism_points.emplace_back(0.3, 0.05, z);
  }
  const std::vector<DemoModel> demos = MakeDemoModels();
  for (const std::string name : {"mug", "chair"}) {
    SCOPED_TRACE(name);
    const auto demo = std::find_if(demos.begin(), demos.end(),
                                   [&](const DemoModel& d) { return d.name == name; });
    ASSERT_NE(demo, demos.end()) << "no demo model named " << name;
    ExpectOrderAgrees(DropMany(demo->mesh, kDrops, 7));
  }
  SCOPED_TRACE("prism");
  const absl::StatusOr<ConvexHull> prism = ComputeConvexHull(prism_points);
  ASSERT_TRUE(prism.ok()) << prism.status();
  ExpectOrderAgrees(DropMany(prism->mesh, kDrops, 11));
}

}  // namespace
}  // namespace afford
