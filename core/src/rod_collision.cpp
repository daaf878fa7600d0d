#include "pliant/core/rod_collision.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

namespace pliant::core {

const char* CollisionMethodName(CollisionMethod method) {
  switch (method) {
    case CollisionMethod::kExact: return "exact";
    case CollisionMethod::kDistanceField: return "distance_field";
  }
  return "unknown";
}

Status MakeCollisionBody(TriangleMesh mesh, bool closed, CollisionBody* out) {
  const Status valid = ValidateTriangleMesh(mesh);
  if (!valid.ok()) return Status::Error("MakeCollisionBody: mesh: " + valid.message());
  // Normals are part of the model; compute them when the caller built the mesh by hand.
  const std::size_t nt = mesh.triangles.size();
  if (mesh.face_normals.size() != nt || mesh.edge_normals.size() != 3 * nt ||
      mesh.vertex_normals.size() != mesh.vertices_m.size()) {
    ComputeMeshNormals(&mesh);
  }
  out->mesh = std::move(mesh);
  out->bvh.Build(out->mesh);
  out->sphere = RitterSphere(out->mesh.vertices_m);
  out->closed = closed;
  // Smooth vertices (design note, 9): every face within kSmoothVertexAngleRad of the pseudo-normal.
  const TriangleMesh& m = out->mesh;
  out->smooth_vertex.assign(m.vertices_m.size(), 1);
  for (std::size_t t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k) {
      const int v = m.triangles[t][k];
      if (!(m.face_normals[t].dot(m.vertex_normals[v]) >= kSmoothVertexCos)) out->smooth_vertex[v] = 0;
    }
  }
  return Status::Ok();
}

bool ShadedContactNormal(const CollisionBody& body, int triangle, TriangleFeature feature,
                         int feature_index, const Eigen::Vector3d& point_on_mesh_m,
                         Eigen::Vector3d* normal) {
  const TriangleMesh& mesh = body.mesh;
  if (triangle < 0 || triangle >= mesh.num_triangles() ||
      body.smooth_vertex.size() != mesh.vertices_m.size() ||
      mesh.face_normals.size() != mesh.triangles.size() ||
      mesh.vertex_normals.size() != mesh.vertices_m.size() || feature_index < 0 ||
      feature_index > 2) {
    return false;
  }
  const Eigen::Vector3i& tri = mesh.triangles[triangle];
  const bool smooth[3] = {body.smooth_vertex[tri[0]] != 0, body.smooth_vertex[tri[1]] != 0,
                          body.smooth_vertex[tri[2]] != 0};
  // Sharp features keep the exact rule: the capsule rounds them.
  if (feature == TriangleFeature::kEdge &&
      !(smooth[feature_index] && smooth[(feature_index + 1) % 3])) {
    return false;
  }
  if (feature == TriangleFeature::kVertex && !smooth[feature_index]) return false;
  const Eigen::Vector3d& fn = mesh.face_normals[triangle];
  // Barycentric coordinates of the point (on the triangle up to round-off), clamped and summed to 1.
  const Eigen::Vector3d& a = mesh.vertices_m[tri[0]];
  const Eigen::Vector3d& b = mesh.vertices_m[tri[1]];
  const Eigen::Vector3d& c = mesh.vertices_m[tri[2]];
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const double n2 = n.squaredNorm();
  if (!(n2 > 0.0)) return false;
  double w[3] = {std::max(0.0, n.dot((c - b).cross(point_on_mesh_m - b)) / n2),
                 std::max(0.0, n.dot((a - c).cross(point_on_mesh_m - c)) / n2),
                 std::max(0.0, n.dot((b - a).cross(point_on_mesh_m - a)) / n2)};
  const double sum = w[0] + w[1] + w[2];
  if (!(sum > 0.0)) return false;
  Eigen::Vector3d ns = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) ns += (w[k] / sum) * (smooth[k] ? mesh.vertex_normals[tri[k]] : fn);
  // Every corner normal lies within kSmoothVertexAngleRad of the face normal, so the sum is at
  // least cos(22.5 deg) long.
  const double len = ns.norm();
  if (!(len > 0.5) || !ns.allFinite()) return false;
  *normal = ns / len;
  return true;
}

RodCapsules MakeRodCapsules(const RodModel& model) {
  RodCapsules rod;
  const int ne = model.num_elements;
  const int nn = model.num_nodes;
  rod.node_position_m = model.rest_position_m;
  rod.node_arc_length_m = model.node_arc_length_m;
  rod.radius_a_m.assign(ne, 0.0);
  rod.radius_b_m.assign(ne, 0.0);
  if (ne <= 0 || nn != ne + 1) return rod;
  // Mid-length arc length and radius of each element.
  auto mid = [&](int e) {
    return 0.5 * (model.node_arc_length_m[e] + model.node_arc_length_m[e + 1]);
  };
  auto rho = [&](int e) { return model.element_section[e].radius_m; };
  // Radius at arc length s on the line through the mid-points of elements e and e + 1.
  auto line = [&](int e, double s) {
    const double m0 = mid(e), m1 = mid(e + 1);
    return rho(e) + (s - m0) / (m1 - m0) * (rho(e + 1) - rho(e));
  };
  std::vector<double> node_radius(nn, rho(0));
  if (ne >= 2) {
    for (int i = 1; i < nn - 1; ++i) node_radius[i] = line(i - 1, model.node_arc_length_m[i]);
    // Ends extrapolated along the first and last pair; a non-positive value (a taper that is not
    // linear) falls back to half the adjacent element's radius.
    const double r0 = line(0, model.node_arc_length_m[0]);
    const double rn = line(ne - 2, model.node_arc_length_m[nn - 1]);
    node_radius[0] = r0 > 0.0 ? r0 : 0.5 * rho(0);
    node_radius[nn - 1] = rn > 0.0 ? rn : 0.5 * rho(ne - 1);
  }
  for (int e = 0; e < ne; ++e) {
    rod.radius_a_m[e] = node_radius[e];
    rod.radius_b_m[e] = node_radius[e + 1];
  }
  return rod;
}

namespace {

// Object frame point of world point x for the pose world <- object.
Eigen::Vector3d ToObject(const Pose& pose, const Eigen::Vector3d& x) {
  return pose.rotation.transpose() * (x - pose.position_m);
}

// Smallest sphere holding spheres a and b.
BoundingSphere Enclose(const BoundingSphere& a, const BoundingSphere& b) {
  const double d = (b.center_m - a.center_m).norm();
  if (d + b.radius_m <= a.radius_m) return a;
  if (d + a.radius_m <= b.radius_m) return b;
  BoundingSphere s;
  s.radius_m = 0.5 * (d + a.radius_m + b.radius_m);
  s.center_m = a.center_m + ((s.radius_m - a.radius_m) / d) * (b.center_m - a.center_m);
  return s;
}

// Sphere around the segment a-b grown by `grow`.
BoundingSphere SegmentSphere(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double grow) {
  BoundingSphere s;
  s.center_m = 0.5 * (a + b);
  s.radius_m = 0.5 * (b - a).norm() + grow;
  return s;
}

// Every entry finite and, with `nonnegative`, >= 0.
bool AllFinite(const std::vector<double>& v, bool nonnegative = false) {
  for (double x : v) {
    if (!std::isfinite(x) || (nonnegative && x < 0.0)) return false;
  }
  return true;
}

// Step 6 of the design note: `f` repeats the accepted contact `a` (capsule_mesh_query.h, step 3).
bool Repeats(const ContactPoint& a, const ContactPoint& f) {
  if ((a.point_on_mesh_m - f.point_on_mesh_m).norm() <= kDuplicatePointM &&
      (a.point_on_segment_m - f.point_on_segment_m).norm() <= kDuplicatePointM) {
    return true;
  }
  constexpr double kCosDuplicate = 1.0 - 0.5 * kDuplicateAngleRad * kDuplicateAngleRad;
  return a.normal.dot(f.normal) >= kCosDuplicate &&
         std::abs((f.point_on_mesh_m - a.point_on_mesh_m).dot(a.normal)) <= kDuplicatePlaneM;
}

// Step 4b of the design note: feature `f` lies on the plane through `point` with normal `normal`
// (normals within kDuplicateAngleRad, mesh point within kDuplicatePlaneM of the plane).
bool OnPlaneOf(const Eigen::Vector3d& point, const Eigen::Vector3d& normal, const ContactPoint& f) {
  constexpr double kCosDuplicate = 1.0 - 0.5 * kDuplicateAngleRad * kDuplicateAngleRad;
  return f.normal.dot(normal) >= kCosDuplicate &&
         std::abs((f.point_on_mesh_m - point).dot(normal)) <= kDuplicatePlaneM;
}

}  // namespace

Status RodCollider::Reset(int num_elements, int num_objects, const RodCollisionOptions& options) {
  auto bad = [](const std::string& field, const std::string& rule, double value) {
    return Status::Error("RodCollider::Reset: " + field + " " + rule + " (got " +
                         std::to_string(value) + ")");
  };
  if (num_elements < 1 || num_elements > kMaxRodElements) {
    return bad("num_elements", "must be in [1, " + std::to_string(kMaxRodElements) + "]",
               num_elements);
  }
  if (num_objects < 0) return bad("num_objects", "must be >= 0", num_objects);
  if (options.max_contacts_per_element < 1) {
    return bad("max_contacts_per_element", "must be >= 1", options.max_contacts_per_element);
  }
  if (options.max_contacts < 1) return bad("max_contacts", "must be >= 1", options.max_contacts);
  if (!std::isfinite(options.margin_m) || options.margin_m < 0.0) {
    return bad("margin_m", "must be finite and >= 0", options.margin_m);
  }
  if (options.max_candidate_triangles < 1) {
    return bad("max_candidate_triangles", "must be >= 1", options.max_candidate_triangles);
  }
  options_ = options;
  num_elements_ = num_elements;
  num_objects_ = num_objects;
  has_previous_ = false;
  previous_nodes_m_.assign(num_elements + 1, Eigen::Vector3d::Zero());
  previous_poses_.assign(num_objects, Pose());
  previous_rod_sphere_ = BoundingSphere();
  previous_.clear();
  previous_.reserve(options.max_contacts);
  current_.clear();
  current_.reserve(options.max_contacts);
  scratch_.Reserve(options.max_candidate_triangles);
  swept_triangles_.assign(options.max_candidate_triangles, 0);
  // A capsule query returns at most kMaxFeatureQueries features (capsule_mesh_query.h).
  features_.assign(kMaxFeatureQueries, ContactPoint());
  feature_source_.assign(kMaxFeatureQueries, -1);
  sources_.clear();
  sources_.reserve(options.max_contacts_per_element + 1);
  pending_.clear();
  // The field path keeps two contacts per sample (CollideElementField).
  pending_.reserve(std::max(options.max_contacts_per_element, 2 * (kMaxFieldSamples + 1)));
  next_key_ = 1;
  return Status::Ok();
}

void RodCollider::Collide(const std::vector<CollisionObject>& objects, const RodCapsules& rod,
                          std::vector<RodContact>* contacts, RodCollisionStats* stats) {
  RodCollisionStats local;
  RodCollisionStats* st = stats != nullptr ? stats : &local;
  *st = RodCollisionStats();
  st->objects = static_cast<int>(objects.size());
  if (contacts->capacity() < static_cast<std::size_t>(options_.max_contacts)) {
    contacts->reserve(options_.max_contacts);
  }
  contacts->clear();

  // Input checks: sizes as given to Reset, bodies present, finite positions, radii >= 0.
  const int nn = num_elements_ + 1;
  bool ok = num_elements_ >= 1 && static_cast<int>(objects.size()) == num_objects_ &&
            static_cast<int>(rod.node_position_m.size()) == nn &&
            static_cast<int>(rod.node_arc_length_m.size()) == nn &&
            static_cast<int>(rod.radius_a_m.size()) == num_elements_ &&
            static_cast<int>(rod.radius_b_m.size()) == num_elements_;
  for (int i = 0; ok && i < nn; ++i) ok = rod.node_position_m[i].allFinite();
  ok = ok && AllFinite(rod.radius_a_m, true) && AllFinite(rod.radius_b_m, true) &&
       AllFinite(rod.node_arc_length_m);
  for (std::size_t o = 0; ok && o < objects.size(); ++o) {
    ok = objects[o].body != nullptr && objects[o].pose.rotation.allFinite() &&
         objects[o].pose.position_m.allFinite();
  }
  if (!ok) {
    st->rejected_input = true;
    has_previous_ = false;
    previous_.clear();
    return;
  }

  // Broad phase, rod level: the rod's sphere (with last tick's when sweeping) against each
  // object's sphere in the world.
  double max_radius = 0.0;
  for (int e = 0; e < num_elements_; ++e) {
    max_radius = std::max({max_radius, rod.radius_a_m[e], rod.radius_b_m[e]});
  }
  const BoundingSphere rod_sphere = RodSphere(rod.node_position_m, max_radius + options_.margin_m);
  const bool sweep = options_.swept_test && has_previous_;
  const BoundingSphere reach_sphere =
      sweep ? Enclose(rod_sphere, previous_rod_sphere_) : rod_sphere;

  current_.clear();
  first_new_key_ = next_key_;
  std::size_t cursor = 0;  // into previous_, sorted by (object, element)
  for (int o = 0; o < num_objects_; ++o) {
    const CollisionObject& object = objects[o];
    // Last tick's contacts with this object.
    while (cursor < previous_.size() && previous_[cursor].object < o) ++cursor;
    const std::size_t object_begin = cursor;
    while (cursor < previous_.size() && previous_[cursor].object == o) ++cursor;
    const std::size_t object_end = cursor;
    BoundingSphere object_sphere;
    object_sphere.center_m =
        object.pose.rotation * object.body->sphere.center_m + object.pose.position_m;
    object_sphere.radius_m = object.body->sphere.radius_m;
    if (!SpheresOverlap(reach_sphere, object_sphere) && object_begin == object_end) continue;
    ++st->objects_queried;
    const bool use_field = options_.method == CollisionMethod::kDistanceField &&
                           object.field != nullptr && !object.field->empty();

    std::size_t pe = object_begin;
    for (int e = 0; e < num_elements_; ++e) {
      // Last tick's contacts of this element with this object.
      while (pe < object_end && previous_[pe].element < e) ++pe;
      const std::size_t element_begin = pe;
      while (pe < object_end && previous_[pe].element == e) ++pe;
      const std::size_t element_end = pe;
      // Broad phase, element level: the capsule's sphere (and last tick's) against the object's.
      const double grow = std::max(rod.radius_a_m[e], rod.radius_b_m[e]) + options_.margin_m;
      BoundingSphere element_sphere =
          SegmentSphere(rod.node_position_m[e], rod.node_position_m[e + 1], grow);
      if (sweep) {
        element_sphere = Enclose(
            element_sphere, SegmentSphere(previous_nodes_m_[e], previous_nodes_m_[e + 1], grow));
      }
      if (!SpheresOverlap(element_sphere, object_sphere) && element_begin == element_end) continue;
      ++st->element_queries;
      if (use_field) {
        CollideElementField(object, o, e, rod, static_cast<int>(element_begin),
                            static_cast<int>(element_end), contacts, st);
      } else {
        CollideElement(object, o, e, rod, static_cast<int>(element_begin),
                       static_cast<int>(element_end), contacts, st);
      }
    }
  }

  // Remember this tick.
  for (int i = 0; i < nn; ++i) previous_nodes_m_[i] = rod.node_position_m[i];
  for (int o = 0; o < num_objects_; ++o) previous_poses_[o] = objects[o].pose;
  previous_rod_sphere_ = rod_sphere;
  std::swap(previous_, current_);
  current_.clear();
  has_previous_ = true;
  st->contacts = static_cast<int>(contacts->size());
}

void RodCollider::CollideElement(const CollisionObject& object, int object_index, int element,
                                 const RodCapsules& rod, int prev_begin, int prev_end,
                                 std::vector<RodContact>* contacts, RodCollisionStats* stats) {
  const CollisionBody& body = *object.body;
  const TriangleMesh& mesh = body.mesh;
  const int e = element;
  // 1. The element in the object frame.
  Capsule cap;
  cap.a_m = ToObject(object.pose, rod.node_position_m[e]);
  cap.b_m = ToObject(object.pose, rod.node_position_m[e + 1]);
  cap.radius_a_m = rod.radius_a_m[e];
  cap.radius_b_m = rod.radius_b_m[e];
  const double max_radius = std::max(cap.radius_a_m, cap.radius_b_m);
  const double reach = max_radius + options_.margin_m;
  const double length = (cap.b_m - cap.a_m).norm();
  const bool have_previous_nodes = has_previous_;
  Eigen::Vector3d prev_a = cap.a_m, prev_b = cap.b_m;
  if (have_previous_nodes) {
    prev_a = ToObject(previous_poses_[object_index], previous_nodes_m_[e]);
    prev_b = ToObject(previous_poses_[object_index], previous_nodes_m_[e + 1]);
  }
  const double displacement = std::max((cap.a_m - prev_a).norm(), (cap.b_m - prev_b).norm());
  const double match_radius = length + displacement + reach;

  // 2. Narrow phase: the distinct local closest features.
  CapsuleQueryOptions query;
  query.margin_m = options_.margin_m;
  query.one_sided = !body.closed;
  const int capacity = static_cast<int>(features_.size());
  int num_features = 0, overflow = 0;
  QueryCapsuleMeshFeatures(mesh, body.bvh, cap, query, &scratch_, capacity, features_.data(),
                           &num_features, &overflow);
  stats->candidate_overflow += overflow;

  // Sources: last tick's contacts of this (object, element), then the swept entry if any.
  sources_.clear();
  bool previous_penetrating = false;
  for (int i = prev_begin; i < prev_end; ++i) {
    sources_.push_back(previous_[i]);
    previous_penetrating = previous_penetrating || previous_[i].penetration_depth_m > 0.0;
  }
  const int num_previous = static_cast<int>(sources_.size());

  // 5. Swept test: paths of points along the axis from last tick's position, earliest
  //    front-to-back crossing of a triangle.
  bool have_entry = false;
  if (options_.swept_test && have_previous_nodes && !previous_penetrating && displacement > 0.0) {
    const double min_radius = std::max(std::min(cap.radius_a_m, cap.radius_b_m), 1e-300);
    const double spacing = 2.0 * min_radius;
    const int samples = static_cast<int>(
        std::clamp(std::ceil(std::max(length, (prev_b - prev_a).norm()) / spacing) + 1.0, 2.0,
                   static_cast<double>(kMaxSweptSamples)));
    double best_u = std::numeric_limits<double>::infinity();
    int best_tri = -1;
    Memory entry;
    const int swept_capacity = static_cast<int>(swept_triangles_.size());
    for (int k = 0; k < samples; ++k) {
      const double t = static_cast<double>(k) / (samples - 1);
      const Eigen::Vector3d p0 = prev_a + t * (prev_b - prev_a);
      const Eigen::Vector3d p1 = cap.a_m + t * (cap.b_m - cap.a_m);
      if (p0 == p1) continue;
      const int found =
          body.bvh.FindTrianglesNearSegment(p0, p1, 0.0, swept_capacity, swept_triangles_.data());
      if (found > swept_capacity) stats->candidate_overflow += found - swept_capacity;
      const int n = std::min(found, swept_capacity);
      for (int i = 0; i < n; ++i) {
        const int tri = swept_triangles_[i];
        const Eigen::Vector3i& v = mesh.triangles[tri];
        const Eigen::Vector3d& va = mesh.vertices_m[v[0]];
        const Eigen::Vector3d& vb = mesh.vertices_m[v[1]];
        const Eigen::Vector3d& vc = mesh.vertices_m[v[2]];
        const Eigen::Vector3d& nf = mesh.face_normals[tri];
        // Front-to-back: p0 strictly in front of the face's plane, p1 on or behind it.
        const double s0 = (p0 - va).dot(nf), s1 = (p1 - va).dot(nf);
        if (!(s0 > 0.0 && s1 <= 0.0)) continue;
        const double u = s0 / (s0 - s1);
        if (u > best_u || (u == best_u && tri >= best_tri)) continue;
        // Inside the triangle (edges included, so a path through an edge is caught).
        const Eigen::Vector3d x = p0 + u * (p1 - p0);
        const Eigen::Vector3d n = (vb - va).cross(vc - va);
        if (n.dot((vc - vb).cross(x - vb)) < 0.0 || n.dot((va - vc).cross(x - vc)) < 0.0 ||
            n.dot((vb - va).cross(x - va)) < 0.0) {
          continue;
        }
        best_u = u;
        best_tri = tri;
        have_entry = true;
        entry.object = object_index;
        entry.element = e;
        entry.point_on_mesh_m = x;
        entry.normal = nf;
        entry.segment_t = t;
        entry.penetration_depth_m = std::numeric_limits<double>::infinity();
      }
    }
    if (have_entry) sources_.push_back(entry);
  }
  const int num_sources = static_cast<int>(sources_.size());

  // 3. Matching: each source takes the nearest unused feature on its side within match radius.
  for (int f = 0; f < num_features; ++f) feature_source_[f] = -1;
  for (int s = 0; s < num_sources; ++s) {
    const Memory& src = sources_[s];
    int best = -1;
    double best_d = match_radius;
    for (int f = 0; f < num_features; ++f) {
      if (feature_source_[f] >= 0) continue;
      if (!(features_[f].normal.dot(src.normal) > 0.0)) continue;
      const double d = (features_[f].point_on_mesh_m - src.point_on_mesh_m).norm();
      if (d <= best_d && (best < 0 || d < best_d)) {
        best = f;
        best_d = d;
      }
    }
    if (best >= 0) feature_source_[best] = s;
  }

  // Plane contact of a source (design note 4): entry-side plane through its mesh point.
  auto plane_contact = [&](const Memory& src, ContactPoint* cp) {
    const double t = src.segment_t;
    const Eigen::Vector3d x = cap.a_m + t * (cap.b_m - cap.a_m);
    const double radius = (1.0 - t) * cap.radius_a_m + t * cap.radius_b_m;
    const double gap = (x - src.point_on_mesh_m).dot(src.normal);
    const double depth = radius - gap;
    if (!(depth > -options_.margin_m)) return false;
    const Eigen::Vector3d y = x - gap * src.normal;
    // The plane stands for the wall only where the wall is: its projection within reach.
    int tri = -1;
    SegmentTriangleClosest closest;
    if (!body.bvh.FindClosestTriangle(mesh, y, y, reach, &tri, &closest)) return false;
    cp->point_on_mesh_m = y;
    cp->point_on_segment_m = x;
    cp->segment_t = t;
    cp->distance_m = std::abs(gap);
    cp->signed_distance_m = gap;
    cp->penetration_depth_m = depth;
    cp->normal = src.normal;
    cp->triangle = tri;
    cp->feature = closest.feature;
    cp->feature_index = closest.feature_index;
    return true;
  };

  // 7. Node contacts: the contacts of element e - 1 with this object written so far (the tail of
  //    `contacts`, mirrored one to one by current_), against which element e's are checked at
  //    their shared node e.
  int neighbour_begin = static_cast<int>(contacts->size());
  while (e > 0 && neighbour_begin > 0 && (*contacts)[neighbour_begin - 1].object == object_index &&
         (*contacts)[neighbour_begin - 1].element == e - 1) {
    --neighbour_begin;
  }
  int num_neighbours = static_cast<int>(contacts->size()) - neighbour_begin;
  const double merge_distance =
      std::max(kNodeMergeRelTolerance * cap.radius_a_m, kNodeMergeMinDistanceM);
  const double depth_tolerance =
      std::max(kNodeDepthRelTolerance * cap.radius_a_m, kNodeMergeMinDistanceM);
  constexpr double kCosMerge = 1.0 - 0.5 * kNodeMergeAngleRad * kNodeMergeAngleRad;
  const double cos_redundant = std::cos(kNodeRedundantAngleRad);
  const Eigen::Vector3d neighbour_a =
      num_neighbours > 0 ? ToObject(object.pose, rod.node_position_m[e - 1]) : cap.a_m;
  // Axis point (object frame) of neighbour contact i.
  auto neighbour_x = [&](int i) {
    return Eigen::Vector3d(neighbour_a + current_[i].segment_t * (cap.a_m - neighbour_a));
  };
  // 7b. An end contact (axis point x_end at node e, depth d_end, normal n_end, not swept or
  //     persisted) is redundant given a contact of the other element with its axis point x
  //     inside that element (farther than merge_distance from both of its nodes), normal within
  //     kNodeRedundantAngleRad of n_end and depth d > d_end + |x - x_end|^2 / (2 R_flat) - tol.
  auto redundant_given = [&](double d_end, const Eigen::Vector3d& n_end, const Eigen::Vector3d& x,
                             bool inside, const Eigen::Vector3d& n, double d) {
    if (!inside || n.dot(n_end) < cos_redundant) return false;
    const double s2 = (x - cap.a_m).squaredNorm();
    return d - d_end > s2 / (2.0 * kNodeFlatRadiusM) - depth_tolerance;
  };
  auto at_node = [&](const Eigen::Vector3d& x) { return (x - cap.a_m).norm() <= merge_distance; };
  // Index in `contacts` of the neighbour contact that `cp` (at node e) repeats, or -1 (7a).
  auto node_duplicate = [&](const ContactPoint& cp) {
    for (int i = neighbour_begin; i < neighbour_begin + num_neighbours; ++i) {
      const Memory& w = current_[i];
      if (at_node(neighbour_x(i)) &&
          (w.point_on_mesh_m - cp.point_on_mesh_m).norm() <= merge_distance &&
          w.normal.dot(cp.normal) >= kCosMerge) {
        return i;
      }
    }
    return -1;
  };
  // Removes neighbour contact w from the tick's list (7a, 7b).
  auto remove_neighbour = [&](int w) {
    const RodContact& dropped = (*contacts)[w];
    stats->swept_contacts -= dropped.swept;
    stats->persisted_contacts -= dropped.persisted;
    contacts->erase(contacts->begin() + w);
    current_.erase(current_.begin() + w);
    --num_neighbours;
  };
  // The persisting key of two, for a contact that replaces another: `mine` unless it is new
  // (0 or >= first_new_key_) and `other` persists.
  auto keep_key = [&](std::uint64_t mine, std::uint64_t other) {
    const bool mine_persists = mine != 0 && mine < first_new_key_;
    return !mine_persists && other != 0 && other < first_new_key_ ? other : mine;
  };

  pending_.clear();
  const int max_pending = options_.max_contacts_per_element;
  auto accept = [&](const ContactPoint& cp, std::uint64_t key, bool swept, bool persisted) {
    bool merged = false;
    if (num_neighbours > 0 && at_node(cp.point_on_segment_m)) {
      // 7a. Coincident with a contact of e - 1 at node e: one is kept, a persisting key, the
      //     older of two, else e - 1's.
      const int w = node_duplicate(cp);
      if (w >= 0) {
        ++stats->merged_node_contacts;
        const std::uint64_t w_key = current_[w].key;
        const bool w_persists = w_key < first_new_key_;
        if (!(key != 0 && (!w_persists || key < w_key))) {  // element e - 1's is kept
          current_[w].node_merged = true;
          return;
        }
        remove_neighbour(w);
        merged = true;
      } else if (!swept && !persisted) {
        // 7b. An end contact of e at node e against an interior contact of e - 1.
        for (int i = neighbour_begin; i < neighbour_begin + num_neighbours; ++i) {
          const Eigen::Vector3d x = neighbour_x(i);
          const bool inside = !at_node(x) && (x - neighbour_a).norm() > merge_distance;
          if (redundant_given(cp.penetration_depth_m, cp.normal, x, inside, current_[i].normal,
                              current_[i].penetration_depth_m)) {
            ++stats->redundant_node_contacts;
            const std::uint64_t k = keep_key(current_[i].key, key);
            (*contacts)[i].key = k;
            current_[i].key = k;
            return;
          }
        }
      }
    }
    if (static_cast<int>(pending_.size()) >= max_pending) {
      ++stats->dropped_element_contacts;
      return;
    }
    Pending p;
    p.cp = cp;
    p.key = key;
    p.swept = swept;
    p.persisted = persisted;
    p.node_merged = merged;
    pending_.push_back(p);
  };
  // 6. A feature repeats or contradicts an accepted contact.
  auto rejected = [&](const ContactPoint& f) {
    for (const Pending& p : pending_) {
      if (Repeats(p.cp, f)) return true;
      const bool opposed = f.normal.dot(p.cp.normal) < 0.0;
      if (opposed && (p.swept || p.persisted)) return true;
      if (opposed && f.signed_distance_m <= 0.0 && p.cp.signed_distance_m <= 0.0) return true;
    }
    return false;
  };

  // 3-4. Sources first: last tick's contacts (coherence), then the swept entry.
  for (int s = 0; s < num_sources; ++s) {
    const bool is_entry = s >= num_previous;
    if (!is_entry && !options_.coherence) continue;
    const Memory& src = sources_[s];
    int matched = -1;
    for (int f = 0; f < num_features && matched < 0; ++f) {
      if (feature_source_[f] == s) matched = f;
    }
    const std::uint64_t key = is_entry ? 0 : src.key;
    if (matched >= 0) {
      // 4b. A feature behind the source's own plane (same face, axis point inside) measures its
      //     depth at the axis point nearest the face, which underestimates the half-space depth
      //     once the element is wholly behind the face: the entry-side plane at last tick's
      //     segment_t continues it when deeper.
      const ContactPoint& f = features_[matched];
      ContactPoint pc;
      if (!is_entry && src.penetration_depth_m > 0.0 && f.signed_distance_m <= 0.0 &&
          OnPlaneOf(src.point_on_mesh_m, src.normal, f) && plane_contact(src, &pc) &&
          pc.penetration_depth_m > f.penetration_depth_m) {
        if (!rejected(pc)) accept(pc, key, false, true);
        continue;
      }
      if (!rejected(f)) accept(f, key, is_entry, false);
      continue;
    }
    if (!is_entry && !(src.penetration_depth_m > 0.0)) continue;  // a near contact just ends
    ContactPoint cp;
    if (plane_contact(src, &cp) && !rejected(cp)) accept(cp, key, is_entry, !is_entry);
  }
  // 6. The remaining features, nearest first.
  for (int f = 0; f < num_features; ++f) {
    const int s = feature_source_[f];
    if (s >= 0 && (options_.coherence || s >= num_previous)) continue;  // accepted above
    if (rejected(features_[f])) continue;
    accept(features_[f], s >= 0 ? sources_[s].key : 0, false, false);
  }

  // 7b. End contacts of e - 1 at node e (not merged in 7a, not swept or persisted) against the
  //     interior contacts of e; a persisting key passes to a new contact that replaces it.
  for (int i = neighbour_begin; i < neighbour_begin + num_neighbours;) {
    const RodContact& a = (*contacts)[i];
    const Memory& m = current_[i];
    bool redundant = false;
    if (!m.node_merged && !a.swept && !a.persisted && at_node(neighbour_x(i))) {
      for (Pending& p : pending_) {
        const Eigen::Vector3d& x = p.cp.point_on_segment_m;
        const bool inside = !at_node(x) && (x - cap.b_m).norm() > merge_distance;
        if (redundant_given(m.penetration_depth_m, m.normal, x, inside, p.cp.normal,
                            p.cp.penetration_depth_m)) {
          p.key = keep_key(p.key, m.key);
          redundant = true;
          break;
        }
      }
    }
    if (!redundant) {
      ++i;
      continue;
    }
    ++stats->redundant_node_contacts;
    remove_neighbour(i);
  }

  // 8. Write to the world, remember in the object frame.
  WritePending(object, object_index, e, rod, contacts, stats);
}

void RodCollider::WritePending(const CollisionObject& object, int object_index, int element,
                               const RodCapsules& rod, std::vector<RodContact>* contacts,
                               RodCollisionStats* stats) {
  const int e = element;
  const Eigen::Matrix3d& rot = object.pose.rotation;
  const Eigen::Vector3d& pos = object.pose.position_m;
  const Eigen::Vector3d& wa = rod.node_position_m[e];
  const Eigen::Vector3d& wb = rod.node_position_m[e + 1];
  for (const Pending& p : pending_) {
    if (static_cast<int>(contacts->size()) >= options_.max_contacts) {
      ++stats->dropped_contacts;
      continue;
    }
    RodContact c;
    c.object = object_index;
    c.element = e;
    c.segment_t = p.cp.segment_t;
    c.arc_length_m =
        (1.0 - c.segment_t) * rod.node_arc_length_m[e] + c.segment_t * rod.node_arc_length_m[e + 1];
    c.point_on_rod_m = wa + c.segment_t * (wb - wa);
    c.point_on_mesh_m = rot * p.cp.point_on_mesh_m + pos;
    c.normal = rot * p.cp.normal;
    c.penetration_depth_m = p.cp.penetration_depth_m;
    Eigen::Vector3d shaded;
    if (options_.force_shading && !p.field && !p.swept && !p.persisted && object.body != nullptr &&
        ShadedContactNormal(*object.body, p.cp.triangle, p.cp.feature, p.cp.feature_index,
                            p.cp.point_on_mesh_m, &shaded)) {
      // 9. The shaded plane through the mesh point: the depth of the axis point along n_s.
      const double t = p.cp.segment_t;
      const double radius = (1.0 - t) * rod.radius_a_m[e] + t * rod.radius_b_m[e];
      c.normal = rot * shaded;
      c.penetration_depth_m =
          radius - shaded.dot(p.cp.point_on_segment_m - p.cp.point_on_mesh_m);
    }
    c.triangle = p.cp.triangle;
    c.feature = p.cp.feature;
    c.feature_index = p.cp.feature_index;
    c.key = p.key != 0 ? p.key : next_key_++;
    c.swept = p.swept;
    c.persisted = p.persisted;
    c.field_side = p.field ? p.side : -1;
    contacts->push_back(c);
    stats->swept_contacts += c.swept;
    stats->persisted_contacts += c.persisted;
    Memory m;
    m.object = object_index;
    m.element = e;
    m.key = c.key;
    m.point_on_mesh_m = p.cp.point_on_mesh_m;
    m.normal = p.cp.normal;
    m.segment_t = p.cp.segment_t;
    m.penetration_depth_m = p.cp.penetration_depth_m;
    m.node_merged = p.node_merged;
    m.side = p.side;
    current_.push_back(m);
  }
}

void RodCollider::CollideElementField(const CollisionObject& object, int object_index,
                                      int element, const RodCapsules& rod, int prev_begin,
                                      int prev_end, std::vector<RodContact>* contacts,
                                      RodCollisionStats* stats) {
  const DistanceField& field = *object.field;
  const int e = element;
  const Eigen::Vector3d a = ToObject(object.pose, rod.node_position_m[e]);
  const Eigen::Vector3d b = ToObject(object.pose, rod.node_position_m[e + 1]);
  const double ra = rod.radius_a_m[e], rb = rod.radius_b_m[e];
  // Samples: n from the rest length, so each sample keeps its t (and its keys) while the rod bends.
  const double rest_length = rod.node_arc_length_m[e + 1] - rod.node_arc_length_m[e];
  const double spacing = std::max(std::min(ra, rb), 1e-300);
  const int n = static_cast<int>(std::clamp(std::ceil(std::abs(rest_length) / spacing), 1.0,
                                            static_cast<double>(kMaxFieldSamples)));
  pending_.clear();
  auto add = [&](const Eigen::Vector3d& x, double t, double depth, const Eigen::Vector3d& normal,
                 double gap, int triangle, int side) {
    Pending p;
    p.cp.point_on_segment_m = x;
    p.cp.point_on_mesh_m = x - gap * normal;
    p.cp.segment_t = t;
    p.cp.distance_m = std::abs(gap);
    p.cp.signed_distance_m = gap;
    p.cp.penetration_depth_m = depth;
    p.cp.normal = normal;
    p.cp.triangle = triangle;
    p.cp.feature = TriangleFeature::kFace;
    p.cp.feature_index = 0;
    p.side = side;  // 0: the nearest wall, 1: the far side's (below)
    p.field = true;
    // The key of last tick's contact at this sample and side, if any.
    for (int i = prev_begin; i < prev_end && options_.coherence; ++i) {
      if (previous_[i].segment_t == t && previous_[i].side == side) {
        p.key = previous_[i].key;
        break;
      }
    }
    pending_.push_back(p);
  };
  for (int k = e == 0 ? 0 : 1; k <= n; ++k) {
    const double t = static_cast<double>(k) / n;
    const Eigen::Vector3d x = a + t * (b - a);
    const double r = (1.0 - t) * ra + t * rb;
    // Last tick's contact at this sample on the near side, if it pressed.
    const Memory* pressed = nullptr;
    for (int i = prev_begin; i < prev_end && options_.coherence; ++i) {
      if (previous_[i].segment_t == t && previous_[i].side == 0 && previous_[i].penetration_depth_m > 0.0) {
        pressed = &previous_[i];
        break;
      }
    }
    DistanceSample near;
    const bool sampled = field.Sample(x, &near);
    // Coherence (the exact path's design note, 4): a sample whose axis point was inside the solid
    // last tick (depth > r), or that left the band, keeps last tick's plane. Inside a wall the
    // field's nearest surface is trustworthy only up to the wall's medial surface; past it the
    // nearest surface is the far one, and the interpolated normal turns toward it (a degree a tick
    // as the rod moves micrometres, so no per-tick jump shows it) and would push the rod through.
    // Measured in sulcus_probe, where the probe tip goes 1.5 mm into a thin gingival margin: the
    // field's contact turned from +y to -z and the force fell from 0.67 N to 0.26 N.
    if (pressed != nullptr && (!sampled || pressed->penetration_depth_m > r)) {
      const double gap = (x - pressed->point_on_mesh_m).dot(pressed->normal);
      const double depth = r - gap;
      if (depth > -options_.margin_m) {
        add(x, t, depth, pressed->normal, gap, sampled ? near.triangle : -1, 0);
        pending_.back().persisted = true;
      }
      continue;
    }
    if (!sampled) continue;
    const double depth = r - near.distance_m;
    if (depth > -options_.margin_m) add(x, t, depth, near.normal, near.distance_m, near.triangle, 0);
    // The far side: the capsule's surface point facing away from the nearest wall, against the
    // wall it may meet there (the other side of a lumen). Its gap along that wall's normal m is
    // r + d(x + r n) to first order, so its depth is -d(x + r n).
    DistanceSample far;
    const Eigen::Vector3d y = x + r * near.normal;
    if (!field.Sample(y, &far) || !(far.normal.dot(near.normal) < 0.0)) continue;
    const double far_depth = -far.distance_m;
    if (far_depth > -options_.margin_m) {
      add(x, t, far_depth, far.normal, r + far.distance_m, far.triangle, 1);
    }
  }
  WritePending(object, object_index, e, rod, contacts, stats);
}

namespace {

// The neighbour rule of ContactLengthWeights for contact i against j: updates left and right.
inline void WeighNeighbour(const std::vector<RodContact>& contacts, int i, int j, double patch_m,
                           double inv_blend, double* left, double* right) {
  const RodContact& a = contacts[i];
  const RodContact& b = contacts[j];
  if (b.object != a.object || !(a.normal.dot(b.normal) > 0.5)) return;
  const double d = b.arc_length_m - a.arc_length_m;
  const double g = std::abs(d);
  if (!(g < patch_m)) return;
  const double s = std::clamp(b.penetration_depth_m * inv_blend, 0.0, 1.0);
  const double eff = g + (1.0 - s) * (patch_m - g);
  // Equal arc lengths (two features of one element end): split between the sides by index.
  if (d > 0.0 || (d == 0.0 && j > i)) {
    *right = std::min(*right, eff);
  } else {
    *left = std::min(*left, eff);
  }
}

}  // namespace

void ContactLengthWeights(const std::vector<RodContact>& contacts, double patch_m, double blend_m,
                          std::vector<double>* weights) {
  ContactLengthWeights(contacts, patch_m, blend_m, weights, nullptr);
}

void ContactLengthWeights(const std::vector<RodContact>& contacts, double patch_m, double blend_m,
                          std::vector<double>* weights, std::vector<int>* order) {
  // A floor: the contact solves divide by the stiffness (compliance 1 / k, anchors F / k_t).
  constexpr double kMinContactWeight = 1e-3;
  const int m = static_cast<int>(contacts.size());
  weights->resize(m);
  if (!(patch_m > 0.0)) {
    for (int i = 0; i < m; ++i) (*weights)[i] = 1.0;
    return;
  }
  const double inv_blend = blend_m > 0.0 ? 1.0 / blend_m : 1e300;
  if (order != nullptr) {
    // Arc-length order by insertion sort: the collider writes contacts element by element, so the
    // list is nearly sorted already (O(m) then). NaN arc lengths sort last and meet no neighbour,
    // as in the full scan (g < P is false for them).
    order->resize(m);
    auto before = [&contacts](int x, int y) {
      const double ax = contacts[x].arc_length_m, ay = contacts[y].arc_length_m;
      return ax < ay || (!std::isnan(ax) && std::isnan(ay));
    };
    for (int i = 0; i < m; ++i) {
      int k = i;
      while (k > 0 && before(i, (*order)[k - 1])) {
        (*order)[k] = (*order)[k - 1];
        --k;
      }
      (*order)[k] = i;
    }
  }
  for (int r = 0; r < m; ++r) {
    const int i = order != nullptr ? (*order)[r] : r;
    // Effective gap to the nearest pressing neighbour on each side (rest arc length, m).
    double left = patch_m, right = patch_m;
    if (order == nullptr) {
      for (int j = 0; j < m; ++j) {
        if (j != i) WeighNeighbour(contacts, i, j, patch_m, inv_blend, &left, &right);
      }
    } else if (const double arc = contacts[i].arc_length_m; std::isfinite(arc)) {
      // Only the neighbours within the patch, outward from i in arc-length order.
      for (int q = r - 1; q >= 0 && arc - contacts[(*order)[q]].arc_length_m < patch_m; --q) {
        WeighNeighbour(contacts, i, (*order)[q], patch_m, inv_blend, &left, &right);
      }
      for (int q = r + 1; q < m && contacts[(*order)[q]].arc_length_m - arc < patch_m; ++q) {
        WeighNeighbour(contacts, i, (*order)[q], patch_m, inv_blend, &left, &right);
      }
    }
    const double w = 0.5 * (left + right) / patch_m;
    (*weights)[i] = std::isfinite(w) ? std::clamp(w, kMinContactWeight, 1.0) : 1.0;
  }
}

}  // namespace pliant::core
