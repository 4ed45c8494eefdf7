#include "service/model_records.h"

#include "core/base/status_macros.h"

namespace afford {

absl::StatusOr<std::shared_ptr<const storage::ModelRecord>> ModelRecords::Get(
    const std::string& name) {
  std::lock_guard<std::mutex> lock(mutex_);
  ASSIGN_OR_RETURN(const int64_t revision, store_->Revision());
  if (revision != revision_) {
    records_.clear();
    revision_ = revision;
  }
  if (auto it = records_.find(name); it != records_.end()) return it->second;
  ASSIGN_OR_RETURN(storage::ModelRecord record, store_->GetModel(name, false));
  auto kept = std::make_shared<const storage::ModelRecord>(std::move(record));
  records_[name] = kept;
  return kept;
}

}  // namespace afford
