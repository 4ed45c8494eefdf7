#include "core/stable_poses/stable_poses.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <queue>
#include <tuple>
#include <unordered_map>
#include <unordered_set>

namespace afford {
namespace {

uint64_t UndirectedEdgeKey(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<uint64_t>(static_cast<uint32_t>(a)) << 32) | static_cast<uint32_t>(b);
}

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// Agglomerative clustering of adjacent hull triangles into planar faces: the pair of adjacent
// clusters whose normals are closest is merged first, as long as every triangle of the merged
// cluster stays within `max_angle_rad` of its area-weighted normal.
class PlanarFaceClustering {
 public:
  PlanarFaceClustering(const std::vector<Eigen::Vector3d>& normals,
                       const std::vector<double>& areas,
                       const std::vector<std::pair<int, int>>& adjacent, double max_angle_rad)
      : normals_(normals), cos_max_(std::cos(max_angle_rad)), max_angle_(max_angle_rad) {
    const int n = static_cast<int>(normals.size());
    parent_.resize(n);
    std::iota(parent_.begin(), parent_.end(), 0);
    clusters_.resize(n);
    for (int t = 0; t < n; ++t) {
      clusters_[t].weighted_normal = areas[t] * normals[t];
      clusters_[t].triangles = {t};
    }
    for (const auto& [a, b] : adjacent) {
      clusters_[a].neighbours.push_back(b);
      clusters_[b].neighbours.push_back(a);
      const double angle = AngleBetween(normals[a], normals[b]);
      if (angle < max_angle_) Push(angle, a, b);
    }
    Run();
  }

  int Find(int t) {
    while (parent_[t] != t) t = parent_[t] = parent_[parent_[t]];
    return t;
  }

 private:
  struct Cluster {
    Eigen::Vector3d weighted_normal = Eigen::Vector3d::Zero();
    double max_deviation = 0;  // radians: no triangle is further from the cluster's normal
    std::vector<int> triangles;
    std::vector<int> neighbours;  // triangle or cluster ids; resolve with Find()
    int stamp = 0;
  };
  struct Candidate {
    double angle;
    int a, b, stamp_a, stamp_b;
    // Ties (common on symmetric meshes) break on the ids, so that the merge order depends on
    // the geometry only and not on what else is queued.
    bool operator>(const Candidate& o) const {
      return std::tie(angle, a, b, stamp_a, stamp_b) >
             std::tie(o.angle, o.a, o.b, o.stamp_a, o.stamp_b);
    }
  };

  Eigen::Vector3d Normal(int c) const { return clusters_[c].weighted_normal.normalized(); }

  // Pairs are queued with the lower id first, so a pair has one spelling.
  void Push(double angle, int a, int b) {
    if (b < a) std::swap(a, b);
    queue_.push({angle, a, b, clusters_[a].stamp, clusters_[b].stamp});
  }

  void Run() {
    while (!queue_.empty()) {
      const Candidate top = queue_.top();
      queue_.pop();
      const int a = Find(top.a), b = Find(top.b);
      if (a == b) continue;
      // A stale entry needs no refresh: every merge pushes fresh candidates for all the merged
      // cluster's neighbours, so a current twin of this pair is already queued.
      if (a != top.a || b != top.b || clusters_[a].stamp != top.stamp_a ||
          clusters_[b].stamp != top.stamp_b) {
        continue;
      }
      TryMerge(a, b);
    }
  }

  void TryMerge(int a, int b) {
    const Eigen::Vector3d merged =
        (clusters_[a].weighted_normal + clusters_[b].weighted_normal).normalized();
    // Each cluster keeps a cone (its normal, an upper bound on its triangles' deviation). When
    // the merged cone is narrow enough the triangles need not be visited one by one.
    double deviation = 0;
    for (int c : {a, b}) {
      deviation = std::max(deviation, clusters_[c].max_deviation + AngleBetween(Normal(c), merged));
    }
    if (deviation >= max_angle_) {
      double exact_cos = 1.0;
      for (int c : {a, b}) {
        for (int t : clusters_[c].triangles)
          exact_cos = std::min(exact_cos, normals_[t].dot(merged));
      }
      if (exact_cos < cos_max_) return;
      deviation = std::acos(std::clamp(exact_cos, -1.0, 1.0));
    }
    // The larger cluster absorbs the smaller; on equal sizes the lower id survives.
    if (clusters_[a].triangles.size() < clusters_[b].triangles.size() ||
        (clusters_[a].triangles.size() == clusters_[b].triangles.size() && b < a)) {
      std::swap(a, b);
    }
    Cluster& keep = clusters_[a];
    Cluster& gone = clusters_[b];
    parent_[b] = a;
    keep.weighted_normal += gone.weighted_normal;
    keep.max_deviation = deviation;
    keep.triangles.insert(keep.triangles.end(), gone.triangles.begin(), gone.triangles.end());
    keep.neighbours.insert(keep.neighbours.end(), gone.neighbours.begin(), gone.neighbours.end());
    gone = Cluster{};
    ++keep.stamp;
    // Resolve and deduplicate neighbours, then offer each as a new candidate.
    std::vector<int> roots;
    for (int nb : keep.neighbours) {
      const int r = Find(nb);
      if (r != a) roots.push_back(r);
    }
    std::sort(roots.begin(), roots.end());
    roots.erase(std::unique(roots.begin(), roots.end()), roots.end());
    keep.neighbours = roots;
    const Eigen::Vector3d normal = Normal(a);
    for (int r : roots) {
      const double angle = AngleBetween(normal, Normal(r));
      if (angle < max_angle_) Push(angle, a, r);
    }
  }

  const std::vector<Eigen::Vector3d>& normals_;
  const double cos_max_;
  const double max_angle_;
  std::vector<int> parent_;
  std::vector<Cluster> clusters_;
  std::priority_queue<Candidate, std::vector<Candidate>, std::greater<Candidate>> queue_;
};

double PolygonArea(const std::vector<Eigen::Vector2d>& polygon) {
  double twice = 0;
  for (size_t i = 0; i < polygon.size(); ++i) {
    const auto& a = polygon[i];
    const auto& b = polygon[(i + 1) % polygon.size()];
    twice += a.x() * b.y() - a.y() * b.x();
  }
  return 0.5 * twice;
}

double PointSegmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                            const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

struct PlanarFace {
  std::vector<int> triangles;
  Eigen::Vector3d normal;  // outward
  double solid_angle = 0;
  double com_height = 0;
  double margin = 0;
  double area = 0;
  Eigen::Vector3d basis_u, basis_v;  // u x v = up = -normal
  Eigen::Vector3d com_on_plane;
  std::vector<Eigen::Vector2d> polygon;
  bool stable = false;
  int topples_to = -1;
};

}  // namespace

double TriangleSolidAngle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                          const Eigen::Vector3d& c) {
  const double la = a.norm(), lb = b.norm(), lc = c.norm();
  const double numerator = a.dot(b.cross(c));
  const double denominator = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
  return 2.0 * std::atan2(numerator, denominator);
}

StablePoseResult ComputeStablePoses(const ConvexHull& hull, const Eigen::Vector3d& center_of_mass,
                                    const StablePoseOptions& options) {
  const TriangleMesh& mesh = hull.mesh;
  const int num_tris = static_cast<int>(mesh.faces.size());
  StablePoseResult result;
  result.hull_triangles = num_tris;

  std::vector<Eigen::Vector3d> normals(num_tris);
  std::vector<double> areas(num_tris);
  for (int t = 0; t < num_tris; ++t) {
    normals[t] = mesh.FaceNormal(t);
    areas[t] = mesh.FaceArea(t);
  }
  // Undirected edge -> the two triangles that share it (a hull is a closed 2-manifold).
  std::unordered_map<uint64_t, std::pair<int, int>> edge_faces;
  edge_faces.reserve(num_tris * 3 / 2 + 1);
  for (int t = 0; t < num_tris; ++t) {
    for (int c = 0; c < 3; ++c) {
      auto [it, inserted] = edge_faces.try_emplace(
          UndirectedEdgeKey(mesh.faces[t][c], mesh.faces[t][(c + 1) % 3]), t, -1);
      if (!inserted) it->second.second = t;
    }
  }
  std::vector<std::pair<int, int>> adjacent;
  adjacent.reserve(edge_faces.size());
  for (const auto& [key, tris] : edge_faces) {
    if (tris.second >= 0) adjacent.push_back(tris);
  }
  std::sort(adjacent.begin(), adjacent.end());  // determinism independent of hash order

  PlanarFaceClustering clustering(normals, areas, adjacent,
                                  options.coplanar_angle_deg * M_PI / 180.0);
  std::unordered_map<int, int> face_of_root;
  std::vector<int> face_of_tri(num_tris);
  std::vector<PlanarFace> faces;
  for (int t = 0; t < num_tris; ++t) {
    const int root = clustering.Find(t);
    auto [it, inserted] = face_of_root.try_emplace(root, static_cast<int>(faces.size()));
    if (inserted) faces.emplace_back();
    faces[it->second].triangles.push_back(t);
    face_of_tri[t] = it->second;
  }
  result.planar_faces = static_cast<int>(faces.size());

  const double diagonal = ComputeBoundingBox(mesh.vertices).Diagonal();
  const double min_margin = options.min_relative_margin * diagonal;
  double total_solid_angle = 0;
  for (PlanarFace& face : faces) {
    Eigen::Vector3d weighted = Eigen::Vector3d::Zero();
    for (int t : face.triangles) {
      weighted += areas[t] * normals[t];
      const Eigen::Vector3i& tri = mesh.faces[t];
      face.solid_angle += TriangleSolidAngle(mesh.vertices[tri[0]] - center_of_mass,
                                             mesh.vertices[tri[1]] - center_of_mass,
                                             mesh.vertices[tri[2]] - center_of_mass);
    }
    total_solid_angle += face.solid_angle;
    face.normal = weighted.normalized();
    // The table touches the face's outermost vertex along the normal.
    double offset = -std::numeric_limits<double>::infinity();
    for (int t : face.triangles) {
      for (int c = 0; c < 3; ++c)
        offset = std::max(offset, face.normal.dot(mesh.vertices[mesh.faces[t][c]]));
    }
    face.com_height = offset - face.normal.dot(center_of_mass);
    face.com_on_plane = center_of_mass + face.com_height * face.normal;
    const Eigen::Vector3d up = -face.normal;
    face.basis_u = up.unitOrthogonal();
    face.basis_v = up.cross(face.basis_u);
    std::vector<Eigen::Vector2d> projected;
    for (int t : face.triangles) {
      for (int c = 0; c < 3; ++c) {
        const Eigen::Vector3d d = mesh.vertices[mesh.faces[t][c]] - face.com_on_plane;
        projected.emplace_back(d.dot(face.basis_u), d.dot(face.basis_v));
      }
    }
    face.polygon = ConvexHull2d(std::move(projected));
    face.area = face.polygon.size() >= 3 ? PolygonArea(face.polygon) : 0.0;
    face.margin = face.polygon.size() >= 3
                      ? SignedDistanceInside(face.polygon, Eigen::Vector2d::Zero())
                      : -std::numeric_limits<double>::infinity();
    face.stable = face.com_height > 0 && face.margin > min_margin;
  }

  // Quasi-static toppling: an unstable face tips over the boundary edge nearest to the
  // projected centre of mass onto the hull face on the other side of that edge.
  for (int f = 0; f < static_cast<int>(faces.size()); ++f) {
    PlanarFace& face = faces[f];
    if (face.stable) continue;
    double best = std::numeric_limits<double>::infinity();
    for (int t : face.triangles) {
      for (int c = 0; c < 3; ++c) {
        const int va = mesh.faces[t][c], vb = mesh.faces[t][(c + 1) % 3];
        const auto& tris = edge_faces.at(UndirectedEdgeKey(va, vb));
        const int other = tris.first == t ? tris.second : tris.first;
        if (other < 0 || face_of_tri[other] == f) continue;
        const double d =
            PointSegmentDistance(face.com_on_plane, mesh.vertices[va], mesh.vertices[vb]);
        if (d < best) {
          best = d;
          face.topples_to = face_of_tri[other];
        }
      }
    }
  }

  // Follow each face's toppling chain to a stable face. The centre of mass drops at every step
  // on an exact hull, so a chain that revisits a face can only come from rounding; such a
  // face's share is reported as unresolved. Destinations are memoised: each face is walked once.
  constexpr int kUnknown = -2, kUnresolved = -1, kOnPath = -3;
  std::vector<int> destination(faces.size(), kUnknown);
  std::vector<int> path;
  for (int f = 0; f < static_cast<int>(faces.size()); ++f) {
    path.clear();
    int current = f;
    int end = kUnresolved;
    while (true) {
      if (destination[current] >= 0 || destination[current] == kUnresolved) {
        end = destination[current];
        break;
      }
      if (destination[current] == kOnPath) break;  // a cycle
      if (faces[current].stable) {
        end = current;
        break;
      }
      destination[current] = kOnPath;
      path.push_back(current);
      if (faces[current].topples_to < 0) break;
      current = faces[current].topples_to;
    }
    for (int p : path) destination[p] = end;
    if (faces[f].stable) destination[f] = f;
  }
  std::vector<double> settled(faces.size(), 0.0);
  for (int f = 0; f < static_cast<int>(faces.size()); ++f) {
    const double share = faces[f].solid_angle / total_solid_angle;
    if (destination[f] >= 0) {
      settled[destination[f]] += share;
    } else {
      result.unresolved_probability += share;
    }
  }

  for (int f = 0; f < static_cast<int>(faces.size()); ++f) {
    const PlanarFace& face = faces[f];
    if (!face.stable) continue;
    StablePose pose;
    pose.up = -face.normal;
    const Eigen::Matrix3d rotation =
        Eigen::Quaterniond::FromTwoVectors(pose.up, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    pose.table_from_model.linear() = rotation;
    pose.table_from_model.translation() =
        -(rotation * center_of_mass) + Eigen::Vector3d(0, 0, face.com_height);
    pose.probability = settled[f] / (1.0 - result.unresolved_probability);
    pose.stability_margin_m = face.margin;
    pose.com_height_m = face.com_height;
    pose.tipping_angle_rad = std::atan2(face.margin, face.com_height);
    pose.support_area_m2 = face.area;
    for (const Eigen::Vector2d& p : face.polygon) {
      pose.support_polygon.push_back(face.com_on_plane + p.x() * face.basis_u +
                                     p.y() * face.basis_v);
    }
    result.poses.push_back(std::move(pose));
  }
  std::sort(result.poses.begin(), result.poses.end(), [](const StablePose& a, const StablePose& b) {
    if (a.probability != b.probability) return a.probability > b.probability;
    if (a.support_area_m2 != b.support_area_m2) return a.support_area_m2 > b.support_area_m2;
    return std::lexicographical_compare(a.up.data(), a.up.data() + 3, b.up.data(), b.up.data() + 3);
  });
  return result;
}

}  // namespace afford
