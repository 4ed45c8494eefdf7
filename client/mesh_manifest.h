#pragma once
// CSV manifests of mesh files, as in ../shared/data/meshes/*/manifest.csv: a header row with a
// `file` column (relative to the manifest) and optional `model_name`, `category`,
// `scale_to_m`, `up_axis` and `creator` columns. Quoted fields may hold commas.

#include <filesystem>
#include <string>
#include <vector>

namespace afford::client {

struct ManifestEntry {
  std::filesystem::path file;  // resolved against the manifest's folder
  std::string name;            // model_name, else the file stem
  std::string category;        // empty when the manifest has none
  double scale_to_m = 0;       // 0: not given
  std::string up_axis;         // empty: not given
  std::string creator;         // who made the mesh (`creator` column); empty: not given
};

// False with `error` set for an unreadable file, a missing `file` column or a scale that is
// not a number (the message names the row).
bool ReadMeshManifest(const std::filesystem::path& manifest, std::vector<ManifestEntry>& entries,
                      std::string& error);

// Splits one CSV line; quoted fields may hold commas.
std::vector<std::string> SplitCsvLine(const std::string& line);

}  // namespace afford::client
