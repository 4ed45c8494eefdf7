#pragma once
// Storage records to the API's messages. Proto types stay in the server layer.

#include "absl/status/statusor.h"
#include "affordance/v1/affordance.pb.h"
#include "core/geometry/part_labels.h"
#include "core/parts/part_label_import.h"
#include "service/annotation.h"
#include "service/label_images.h"
#include "service/recognition.h"
#include "storage/model_store.h"

namespace afford {

void ToProto(const storage::ModelRecord& record, affordance::v1::ModelSummary* summary);
// With the affordance states of every stable pose (labels, predictions, geometry resolved)
// and the stored labels.
void ToProto(const storage::ModelRecord& record, affordance::v1::Model* model);
void ToProto(const storage::JobRecord& record, affordance::v1::Job* job);
// `all_metrics`: every candidate; else the selected ones only.
void ToProto(const storage::ClassifierVersionRecord& record, bool all_metrics,
             affordance::v1::ClassifierVersion* version);

// A depth frame's encoding, size, intrinsics and bytes (not yet decoded: DecodeDepthFrame
// checks them). INVALID_ARGUMENT for an unspecified encoding. `f` must outlive the result.
absl::StatusOr<EncodedDepthFrame> FromProto(const affordance::v1::DepthFrame& f);

// A request's frame and options. INVALID_ARGUMENT for a missing frame, an unspecified
// encoding or an unknown view descriptor. `request` must outlive the result (frame bytes).
absl::StatusOr<FrameRequest> FromProto(const affordance::v1::RecognizeRequest& request);
void ToProto(const FrameResult& result, affordance::v1::RecognizeResponse* response);

// Where a mesh's part labels come from; INVALID_ARGUMENT for an empty property name.
absl::StatusOr<PartLabelSource> FromProto(const affordance::v1::PartLabelImport& import);

// A 4x4 row-major rigid transform; INVALID_ARGUMENT, naming `what`, for another size or a
// matrix that is not a rotation and translation.
absl::StatusOr<Eigen::Isometry3d> RigidFromProto(const affordance::v1::Transform& t,
                                                 const std::string& what);
absl::StatusOr<LabelImageRequest> FromProto(const affordance::v1::RenderLabelsRequest& request);

absl::StatusOr<AnnotationConfig> FromProto(const affordance::v1::AnnotationSetup& setup);
void ToProto(const PoseRefinement& refined, affordance::v1::RefinePoseResponse* response);
void ToProto(const AnnotatedFrame& frame, affordance::v1::AnnotateFrameResponse* response);

// 4x4 row-major.
void SetTransform(const Eigen::Matrix4d& m, affordance::v1::Transform* out);

}  // namespace afford
