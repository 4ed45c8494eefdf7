#pragma once
// Storage records to the API's messages. Proto types stay in the server layer.

#include "affordance/v1/affordance.pb.h"
#include "storage/model_store.h"

namespace afford {

void ToProto(const storage::ModelRecord& record, affordance::v1::ModelSummary* summary);
void ToProto(const storage::ModelRecord& record, affordance::v1::Model* model);

}  // namespace afford
