#include "client/mesh_manifest.h"

#include <algorithm>
#include <fstream>

namespace afford::client {

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> fields(1);
  bool quoted = false;
  for (char c : line) {
    if (c == '"') {
      quoted = !quoted;
    } else if (c == ',' && !quoted) {
      fields.emplace_back();
    } else if (c != '\r') {
      fields.back().push_back(c);
    }
  }
  return fields;
}

bool ReadMeshManifest(const std::filesystem::path& manifest, std::vector<ManifestEntry>& entries,
                      std::string& error) {
  std::ifstream in(manifest);
  if (!in) {
    error = "cannot read manifest '" + manifest.string() + "'";
    return false;
  }
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> columns = SplitCsvLine(line);
  auto column = [&](const std::string& name) {
    auto it = std::find(columns.begin(), columns.end(), name);
    return it == columns.end() ? -1 : static_cast<int>(it - columns.begin());
  };
  const int file_col = column("file");
  if (file_col < 0) {
    error = "manifest '" + manifest.string() + "' has no `file` column";
    return false;
  }
  const int name_col = column("model_name"), category_col = column("category"),
            scale_col = column("scale_to_m"), up_col = column("up_axis"),
            creator_col = column("creator");
  int row = 1;
  while (std::getline(in, line)) {
    ++row;
    if (line.find_first_not_of(" \r\t") == std::string::npos) continue;
    const std::vector<std::string> fields = SplitCsvLine(line);
    auto field = [&](int col) {
      return col >= 0 && col < static_cast<int>(fields.size()) ? fields[col] : std::string();
    };
    ManifestEntry entry;
    entry.file = manifest.parent_path() / field(file_col);
    entry.name = field(name_col).empty() ? entry.file.stem().string() : field(name_col);
    entry.category = field(category_col);
    entry.up_axis = field(up_col);
    entry.creator = field(creator_col);
    if (!field(scale_col).empty()) {
      try {
        entry.scale_to_m = std::stod(field(scale_col));
      } catch (const std::exception&) {
        error = "manifest row " + std::to_string(row) + ": scale_to_m '" + field(scale_col) +
                "' is no number";
        return false;
      }
    }
    entries.push_back(entry);
  }
  return true;
}

}  // namespace afford::client
