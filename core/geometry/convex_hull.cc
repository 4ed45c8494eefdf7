#include "core/geometry/convex_hull.h"

#include <algorithm>
#include <cstdio>
#include <limits>
#include <string>
#include <unordered_map>

extern "C" {
#include <libqhull_r/qhull_ra.h>
}

#include <Eigen/Eigenvalues>

#include "absl/strings/str_cat.h"

namespace afford {
namespace {

// Flatness relative to size below which we refuse: a sheet of paper is 1e-4 of its diagonal.
constexpr double kMinRelativeThickness = 1e-5;

double SmallestPrincipalExtent(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) cov += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
  const Eigen::Vector3d axis = solver.eigenvectors().col(0);
  double lo = 0, hi = 0;
  for (const auto& p : points) {
    const double d = axis.dot(p - mean);
    lo = std::min(lo, d);
    hi = std::max(hi, d);
  }
  return hi - lo;
}

}  // namespace

absl::StatusOr<ConvexHull> ComputeConvexHull(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 4) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh has ", points.size(), " distinct vertices; a solid needs at least 4"));
  }
  const BoundingBox box = ComputeBoundingBox(points);
  const double diagonal = box.Diagonal();
  const double thickness = SmallestPrincipalExtent(points);
  if (thickness <= kMinRelativeThickness * diagonal) {
    return absl::InvalidArgumentError(absl::StrCat(
        "mesh has zero volume: all vertices lie within ", thickness, " m of one plane (", diagonal,
        " m across); a model needs a 3D extent to rest on a table"));
  }

  // qhull wants a contiguous coordinate array; centre it for numerical range.
  const Eigen::Vector3d centre = 0.5 * (box.min + box.max);
  std::vector<coordT> coords(points.size() * 3);
  for (size_t i = 0; i < points.size(); ++i) {
    for (int c = 0; c < 3; ++c) coords[3 * i + c] = points[i][c] - centre[c];
  }

  char* error_text = nullptr;
  size_t error_size = 0;
  FILE* error_file = open_memstream(&error_text, &error_size);
  qhT qh_storage;
  qhT* qh = &qh_storage;
  qh_zero(qh, error_file);
  char options[] = "qhull Qt";
  const int exit_code = qh_new_qhull(qh, 3, static_cast<int>(points.size()), coords.data(),
                                     /*ismalloc=*/False, options, /*outfile=*/nullptr, error_file);
  ConvexHull hull;
  if (exit_code == 0) {
    std::unordered_map<int, int> vertex_of_point;
    facetT* facet;
    FORALLfacets {
      if (facet->upperdelaunay) continue;
      int corner_ids[3];
      int n = 0;
      vertexT* vertex;
      vertexT** vertexp;
      FOREACHvertex_(facet->vertices) {
        if (n == 3) break;
        const int pid = qh_pointid(qh, vertex->point);
        auto [it, inserted] =
            vertex_of_point.try_emplace(pid, static_cast<int>(hull.mesh.vertices.size()));
        if (inserted) hull.mesh.vertices.push_back(points[pid]);
        corner_ids[n++] = it->second;
      }
      if (n != 3) continue;
      Eigen::Vector3i tri(corner_ids[0], corner_ids[1], corner_ids[2]);
      const Eigen::Vector3d normal(facet->normal[0], facet->normal[1], facet->normal[2]);
      const auto& v = hull.mesh.vertices;
      if ((v[tri[1]] - v[tri[0]]).cross(v[tri[2]] - v[tri[0]]).dot(normal) < 0) {
        std::swap(tri[1], tri[2]);
      }
      hull.mesh.faces.push_back(tri);
    }
  }
  qh_freeqhull(qh, !qh_ALL);
  int curlong = 0, totlong = 0;
  qh_memfreeshort(qh, &curlong, &totlong);
  std::fclose(error_file);
  const std::string message = error_text ? std::string(error_text, error_size) : "";
  std::free(error_text);
  if (exit_code != 0 || hull.mesh.faces.size() < 4) {
    return absl::InvalidArgumentError(
        absl::StrCat("convex hull failed (qhull code ", exit_code, "): ", message.substr(0, 300)));
  }
  for (int f = 0; f < static_cast<int>(hull.mesh.faces.size()); ++f) {
    const auto& t = hull.mesh.faces[f];
    const auto& v = hull.mesh.vertices;
    hull.area_m2 += hull.mesh.FaceArea(f);
    hull.volume_m3 += v[t[0]].dot(v[t[1]].cross(v[t[2]])) / 6.0;
  }
  return hull;
}

std::vector<Eigen::Vector2d> ConvexHull2d(std::vector<Eigen::Vector2d> pts) {
  std::sort(pts.begin(), pts.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  pts.erase(std::unique(pts.begin(), pts.end()), pts.end());
  if (pts.size() < 3) return pts;
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<Eigen::Vector2d> hull(2 * pts.size());
  size_t k = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
    hull[k++] = pts[i];
  }
  for (size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(hull[k - 2], hull[k - 1], pts[i - 1]) <= 0) --k;
    hull[k++] = pts[i - 1];
  }
  hull.resize(k - 1);
  return hull;
}

double SignedDistanceInside(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p) {
  double inside = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < polygon.size(); ++i) {
    const Eigen::Vector2d a = polygon[i];
    const Eigen::Vector2d e = polygon[(i + 1) % polygon.size()] - a;
    const double len = e.norm();
    if (len == 0) continue;
    inside = std::min(inside, (e.x() * (p.y() - a.y()) - e.y() * (p.x() - a.x())) / len);
  }
  return inside;
}

}  // namespace afford
