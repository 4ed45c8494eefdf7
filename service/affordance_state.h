#pragma once
// From what the database holds for a model (operator labels as rules or per pose, the serving
// version's predictions, the stable poses' geometry) to per-pose labels for training and the
// per-pose affordance states clients see.

#include <array>
#include <vector>

#include "core/affordance/affordances.h"
#include "core/affordance/reorientation.h"
#include "storage/model_store.h"

namespace afford {

using PoseLabelsByAffordance = std::array<std::vector<PoseLabel>, kAffordanceCount>;

// Every stored label expanded onto the model's stable poses; an affordance without a label
// gets an empty vector. Rules use the label's up axis, else the model's.
PoseLabelsByAffordance ExpandModelLabels(const storage::ModelRecord& model);

// True when the model has any operator label (it then joins the training set).
bool HasLabels(const storage::ModelRecord& model);

// Per stable pose, per affordance (core order).
std::vector<PoseAffordances> ResolveModelAffordances(const storage::ModelRecord& model);

// '1', '0', '?', '.' for a per-pose label string.
char PoseLabelChar(PoseLabel label);
PoseLabel PoseLabelFromChar(char c);

}  // namespace afford
