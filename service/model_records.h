#pragma once
// Models' records (poses, labels, the serving predictions; no mesh) as the store gives them,
// kept until the database changes: a recognised object's affordances need its record, and
// reading a model's hundreds of stable poses for every object of every frame is too slow.
// Thread-safe.

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "absl/status/statusor.h"
#include "storage/model_store.h"

namespace afford {

class ModelRecords {
 public:
  explicit ModelRecords(storage::ModelStore* store) : store_(store) {}

  // GetModel(name, without mesh), read again only after a write to the database (any write:
  // a label, a new classifier, another model). NOT_FOUND for an unknown model.
  absl::StatusOr<std::shared_ptr<const storage::ModelRecord>> Get(const std::string& name);

 private:
  storage::ModelStore* store_;
  std::mutex mutex_;
  int64_t revision_ = -1;  // of the records kept
  std::map<std::string, std::shared_ptr<const storage::ModelRecord>> records_;
};

}  // namespace afford
