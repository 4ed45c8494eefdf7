#pragma once
// Storage records to the API's messages. Proto types stay in the server layer.

#include "affordance/v1/affordance.pb.h"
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

}  // namespace afford
