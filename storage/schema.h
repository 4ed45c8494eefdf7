#pragma once
// The database schema as an ordered list of migrations. Migration i (0-based) takes the schema
// from version i to i + 1; PRAGMA user_version records the version reached. Never edit a
// migration that has shipped: append a new one.

#include <string>
#include <vector>

namespace afford::storage {

const std::vector<std::string>& SchemaMigrations();

}  // namespace afford::storage
