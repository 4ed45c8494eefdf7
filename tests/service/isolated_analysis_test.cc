#include "service/isolated_analysis.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/geometry/mesh_io.h"
#include "core/parts/part_label_import.h"
#include "sim/demo_models.h"
#include "tests/testing/status_matchers.h"

namespace afford {
namespace {

using ::afford::testing::IsOk;
using ::afford::testing::StatusIs;

IsolationOptions Isolation() {
  IsolationOptions options;
  options.helper_path = AFFORD_ANALYSE_PATH;
  options.timeout_s = 120;
  return options;
}

TEST(IsolatedAnalysisTest, TheChildGivesWhatTheServerWouldHaveMeasured) {
  for (const DemoModel& demo : MakeDemoModels()) {
    if (demo.name != "mug" && demo.name != "chair") continue;
    SCOPED_TRACE(demo.name);
    const std::string bytes = demo.part_labels.empty()
                                  ? WritePlyBinary(demo.mesh)
                                  : WriteLabelledPlyBinary(demo.mesh, demo.part_labels);
    UploadAnalysisOptions options;
    options.format = "ply";
    if (!demo.part_labels.empty()) options.part_labels.kind = PartLabelSource::Kind::kPlyProperty;
    const absl::StatusOr<UploadAnalysis> here = AnalyseUpload(bytes, options);
    const absl::StatusOr<UploadAnalysis> child = IsolatedAnalyser(Isolation())(bytes, options);
    ASSERT_THAT(here, IsOk());
    ASSERT_THAT(child, IsOk());
    const storage::ModelRecord& a = here->record;
    const storage::ModelRecord& b = child->record;
    EXPECT_EQ(a.vertex_count, b.vertex_count);
    EXPECT_EQ(a.face_count, b.face_count);
    EXPECT_EQ(a.watertight, b.watertight);
    EXPECT_EQ(a.volume_m3, b.volume_m3);
    EXPECT_EQ(a.hull_volume_m3, b.hull_volume_m3);
    EXPECT_EQ(a.center_of_mass, b.center_of_mass);
    EXPECT_EQ(a.bbox_min, b.bbox_min);
    EXPECT_EQ(a.bbox_max, b.bbox_max);
    EXPECT_EQ(a.warnings, b.warnings);
    EXPECT_EQ(a.part_labels, b.part_labels);
    EXPECT_EQ(a.part_labels.empty(), demo.part_labels.empty());
    ASSERT_EQ(a.stable_poses.size(), b.stable_poses.size());
    for (size_t i = 0; i < a.stable_poses.size(); ++i) {
      EXPECT_EQ(a.stable_poses[i].table_from_model, b.stable_poses[i].table_from_model);
      EXPECT_EQ(a.stable_poses[i].probability, b.stable_poses[i].probability);
      EXPECT_EQ(a.stable_poses[i].support_polygon, b.stable_poses[i].support_polygon);
      EXPECT_EQ(a.stable_poses[i].evidence, b.stable_poses[i].evidence);
      EXPECT_FALSE(b.stable_poses[i].evidence.empty());
    }
    EXPECT_EQ(here->mesh.vertices, child->mesh.vertices);
    EXPECT_EQ(here->mesh.faces, child->mesh.faces);
  }
}

TEST(IsolatedAnalysisTest, TheChildsRefusalIsTheAnalysisRefusal) {
  UploadAnalysisOptions options;
  options.format = "obj";
  const std::string flat = "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n";
  const absl::StatusOr<UploadAnalysis> here = AnalyseUpload(flat, options);
  const absl::StatusOr<UploadAnalysis> child = IsolatedAnalyser(Isolation())(flat, options);
  ASSERT_THAT(here, StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_EQ(child.status(), here.status());
}

TEST(IsolatedAnalysisTest, LimitsOutOfRangeAreRefused) {
  IsolationOptions options = Isolation();
  EXPECT_THAT(ValidateIsolationOptions(options), IsOk());
  options.memory_mb = 100;
  EXPECT_THAT(ValidateIsolationOptions(options),
              StatusIs(absl::StatusCode::kInvalidArgument, "256 to 1048576"));
  options = Isolation();
  options.timeout_s = 0;
  EXPECT_THAT(ValidateIsolationOptions(options),
              StatusIs(absl::StatusCode::kInvalidArgument, "1 to 86400"));
  options = Isolation();
  options.helper_path = "/nonexistent/affordd-analyse";
  EXPECT_THAT(ValidateIsolationOptions(options),
              StatusIs(absl::StatusCode::kInvalidArgument, "is not an executable"));
}

}  // namespace
}  // namespace afford
