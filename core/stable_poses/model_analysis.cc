#include "core/stable_poses/model_analysis.h"

#include <openssl/evp.h>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace afford {

absl::StatusOr<ModelAnalysis> AnalyzeModel(std::string_view mesh_bytes,
                                           const ModelAnalysisOptions& options) {
  ModelAnalysis analysis;
  ASSIGN_OR_RETURN(analysis.imported, ImportMesh(mesh_bytes, options.import));
  const TriangleMesh& mesh = analysis.imported.mesh;
  analysis.warnings = analysis.imported.warnings;
  analysis.bounding_box = ComputeBoundingBox(mesh.vertices);
  ASSIGN_OR_RETURN(const ConvexHull hull, ComputeConvexHull(mesh.vertices));
  analysis.hull_volume_m3 = hull.volume_m3;
  analysis.mass = ComputeMassProperties(mesh);
  if (!analysis.mass.watertight) {
    analysis.warnings.push_back(
        "surface is open (not watertight): centre of mass taken from the surface, as a thin "
        "shell of uniform density");
  } else if (analysis.mass.center_of_mass_method != "solid") {
    analysis.warnings.push_back(
        "closed surface encloses no volume: centre of mass taken from the surface");
  }
  analysis.stable = ComputeStablePoses(hull, analysis.mass.center_of_mass, options.stable_poses);
  if (analysis.stable.poses.empty()) {
    return absl::InvalidArgumentError(
        "mesh has no stable pose: its centre of mass projects outside every face of its "
        "convex hull (is the surface self-intersecting?)");
  }
  return analysis;
}

absl::StatusOr<Eigen::Vector3d> ParseUpAxis(std::string_view axis) {
  const std::string a = absl::AsciiStrToUpper(absl::StripAsciiWhitespace(std::string(axis)));
  if (a.size() == 2 && (a[0] == '+' || a[0] == '-') && a[1] >= 'X' && a[1] <= 'Z') {
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    v[a[1] - 'X'] = a[0] == '+' ? 1.0 : -1.0;
    return v;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("up axis '", std::string(axis), "' is not one of +X, -X, +Y, -Y, +Z, -Z"));
}

absl::StatusOr<double> ParseUnits(std::string_view units) {
  const std::string u = absl::AsciiStrToLower(absl::StripAsciiWhitespace(std::string(units)));
  if (u == "m") return 1.0;
  if (u == "cm") return 0.01;
  if (u == "mm") return 0.001;
  if (u == "in") return 0.0254;
  return absl::InvalidArgumentError(
      absl::StrCat("units '", std::string(units), "' are not one of mm, cm, m, in"));
}

std::string Sha256Hex(std::string_view bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr);
  static const char kHex[] = "0123456789abcdef";
  std::string hex;
  hex.reserve(2 * length);
  for (unsigned i = 0; i < length; ++i) {
    hex.push_back(kHex[digest[i] >> 4]);
    hex.push_back(kHex[digest[i] & 15]);
  }
  return hex;
}

}  // namespace afford
