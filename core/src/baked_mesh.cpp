#include "pliant/core/baked_mesh.h"

#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <system_error>
#include <utility>

namespace pliant::core {
namespace {

namespace fs = std::filesystem;

// Flag bits of the header.
constexpr std::uint32_t kFlagBodiesSplit = 1u;
constexpr std::uint32_t kKnownFlags = kFlagBodiesSplit;

// Fixed bytes of a body besides its arrays: closed, V, T, N, sphere.
constexpr std::uint64_t kBodyFixedBytes = 4 + 12 + 32;
// Smallest repair record: two empty strings and a count.
constexpr std::uint64_t kMinRepairBytes = 12;

std::string Hex32(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%08x", static_cast<unsigned>(v));
  return buf;
}

// zlib's CRC-32 in chunks that fit its uInt length.
std::uint32_t Crc32(const unsigned char* data, std::uint64_t size) {
  uLong crc = crc32(0L, Z_NULL, 0);
  constexpr std::uint64_t kChunk = std::uint64_t{1} << 30;
  while (size > 0) {
    const std::uint64_t n = std::min(size, kChunk);
    crc = crc32(crc, data, static_cast<uInt>(n));
    data += n;
    size -= n;
  }
  return static_cast<std::uint32_t>(crc);
}

// Bytes of a body with V vertices, T triangles and N nodes (the design note's table).
std::uint64_t BodyBytes(std::uint64_t v, std::uint64_t t, std::uint64_t n) {
  return kBodyFixedBytes + 48 * v + 160 * t + 56 * n;
}

// True on a little-endian host: arrays then go to and from the file with one copy.
constexpr bool kLittleEndianHost = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;

static_assert(sizeof(Eigen::Vector3d) == 24 && sizeof(Eigen::Vector3i) == 12,
              "Eigen fixed vectors must be unpadded for the bulk array copies");

// Reverses each `width`-byte word of `bytes` in place (big-endian hosts only).
void SwapWords(unsigned char* bytes, size_t count, size_t width) {
  for (size_t i = 0; i < count; ++i) std::reverse(bytes + i * width, bytes + (i + 1) * width);
}

std::uint32_t DecodeU32(const unsigned char* b) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(b[i]) << (8 * i);
  return v;
}

double DecodeF64(const unsigned char* b) {
  std::uint64_t bits = 0;
  for (int i = 0; i < 8; ++i) bits |= static_cast<std::uint64_t>(b[i]) << (8 * i);
  double v;
  std::memcpy(&v, &bits, sizeof(v));
  return v;
}

// ---- Little-endian writer -------------------------------------------------------------------

class Writer {
 public:
  explicit Writer(std::string* out) : out_(out) {}
  void U32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out_->push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
  }
  void U64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) out_->push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
  }
  void I32(std::int32_t v) { U32(static_cast<std::uint32_t>(v)); }
  void F64(double v) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof(bits));
    U64(bits);
  }
  void Vec(const Eigen::Vector3d& v) {
    F64(v.x());
    F64(v.y());
    F64(v.z());
  }
  void Str(const std::string& s) {
    U32(static_cast<std::uint32_t>(s.size()));
    out_->append(s);
  }
  // `count` words of `width` bytes from `src`, little-endian.
  void Words(const void* src, size_t count, size_t width) {
    const size_t at = out_->size();
    out_->append(static_cast<const char*>(src), count * width);
    if (!kLittleEndianHost) {
      SwapWords(reinterpret_cast<unsigned char*>(out_->data() + at), count, width);
    }
  }

 private:
  std::string* out_;
};

// ---- Bounded little-endian reader -----------------------------------------------------------

// Reads at most `budget` bytes from `f`; a read past the budget, or a short read, fails.
class Reader {
 public:
  Reader(std::FILE* f, std::uint64_t budget) : f_(f), left_(budget) {}
  std::uint64_t left() const { return left_; }
  bool Raw(void* dst, std::uint64_t n) {
    if (n > left_) return false;
    if (n > 0 && std::fread(dst, 1, static_cast<size_t>(n), f_) != n) return false;
    left_ -= n;
    return true;
  }
  bool U32(std::uint32_t* v) {
    unsigned char b[4];
    if (!Raw(b, 4)) return false;
    *v = 0;
    for (int i = 0; i < 4; ++i) *v |= static_cast<std::uint32_t>(b[i]) << (8 * i);
    return true;
  }
  bool U64(std::uint64_t* v) {
    unsigned char b[8];
    if (!Raw(b, 8)) return false;
    *v = 0;
    for (int i = 0; i < 8; ++i) *v |= static_cast<std::uint64_t>(b[i]) << (8 * i);
    return true;
  }
  bool I32(std::int32_t* v) {
    std::uint32_t u;
    if (!U32(&u)) return false;
    std::memcpy(v, &u, sizeof(u));
    return true;
  }
  bool F64(double* v) {
    std::uint64_t bits;
    if (!U64(&bits)) return false;
    std::memcpy(v, &bits, sizeof(bits));
    return true;
  }
  bool Vec(Eigen::Vector3d* v) { return F64(&v->x()) && F64(&v->y()) && F64(&v->z()); }
  // `count` little-endian words of `width` bytes straight into `dst`.
  bool Words(void* dst, std::uint64_t count, size_t width) {
    if (!Raw(dst, count * width)) return false;
    if (!kLittleEndianHost) SwapWords(static_cast<unsigned char*>(dst), count, width);
    return true;
  }
  // A string of at most kMaxBakedStringBytes; `*too_long` tells that case from the end of data.
  bool Str(std::string* s, bool* too_long) {
    std::uint32_t n;
    *too_long = false;
    if (!U32(&n)) return false;
    if (n > kMaxBakedStringBytes) {
      *too_long = true;
      return false;
    }
    if (left_ < n) return false;
    s->resize(n);
    return Raw(s->data(), n);
  }

 private:
  std::FILE* f_;
  std::uint64_t left_;
};

// ---- Validation shared by save and load ------------------------------------------------------

std::string BodyName(size_t i) { return "body " + std::to_string(i); }

bool UnitWithin(const Eigen::Vector3d& n) {
  return std::abs(n.norm() - 1.0) <= kBakedNormalTolerance;  // false for NaN and Inf
}

// The mesh of a body: ValidateTriangleMesh, normal array sizes, unit normals (a vertex normal may
// be zero only for a vertex no triangle uses).
Status CheckBodyMesh(size_t index, const TriangleMesh& mesh) {
  const std::string name = BodyName(index);
  if (Status s = ValidateTriangleMesh(mesh); !s.ok())
    return Status::Error(name + ": " + s.message());
  const size_t nt = mesh.triangles.size(), nv = mesh.vertices_m.size();
  if (mesh.face_normals.size() != nt || mesh.vertex_normals.size() != nv ||
      mesh.edge_normals.size() != 3 * nt) {
    return Status::Error(name +
                         ": normal arrays must hold T, V and 3 T entries (normals computed)");
  }
  for (size_t t = 0; t < nt; ++t) {
    if (!UnitWithin(mesh.face_normals[t])) {
      return Status::Error(name + ": face normal " + std::to_string(t) +
                           " must be a unit vector (| |n| - 1 | <= 1e-9)");
    }
  }
  for (size_t e = 0; e < 3 * nt; ++e) {
    if (!UnitWithin(mesh.edge_normals[e])) {
      return Status::Error(name + ": edge normal " + std::to_string(e) +
                           " must be a unit vector (| |n| - 1 | <= 1e-9)");
    }
  }
  std::vector<char> used(nv, 0);
  for (const Eigen::Vector3i& tri : mesh.triangles) {
    for (int k = 0; k < 3; ++k) used[tri[k]] = 1;
  }
  for (size_t v = 0; v < nv; ++v) {
    const Eigen::Vector3d& n = mesh.vertex_normals[v];
    const bool zero_unused = !used[v] && n.x() == 0.0 && n.y() == 0.0 && n.z() == 0.0;
    if (!zero_unused && !UnitWithin(n)) {
      return Status::Error(name + ": vertex normal " + std::to_string(v) +
                           " must be a unit vector (| |n| - 1 | <= 1e-9; zero only for an unused "
                           "vertex)");
    }
  }
  return Status::Ok();
}

// The sphere: finite centre, finite radius >= 0, every vertex inside. The test is the one
// RitterSphere guarantees exactly: |v - c| <= r with the same arithmetic.
Status CheckBodySphere(size_t index, const CollisionBody& body) {
  const std::string name = BodyName(index);
  const BoundingSphere& s = body.sphere;
  if (!s.center_m.allFinite() || !std::isfinite(s.radius_m) || !(s.radius_m >= 0.0)) {
    return Status::Error(name + ": bounding sphere must have a finite centre and radius >= 0");
  }
  for (size_t v = 0; v < body.mesh.vertices_m.size(); ++v) {
    if (!((body.mesh.vertices_m[v] - s.center_m).norm() <= s.radius_m)) {
      return Status::Error(name + ": bounding sphere must contain vertex " + std::to_string(v));
    }
  }
  return Status::Ok();
}

// The counts a load accepts: T in [1, kMaxBakedTriangles], V in [3, 3 T].
Status CheckBodyCounts(size_t index, const TriangleMesh& mesh) {
  const long long nt = static_cast<long long>(mesh.triangles.size());
  const long long nv = static_cast<long long>(mesh.vertices_m.size());
  if (nt < 1 || nt > kMaxBakedTriangles) {
    return Status::Error(BodyName(index) + ": triangle count " + std::to_string(nt) +
                         " must be in [1, " + std::to_string(kMaxBakedTriangles) + "]");
  }
  if (nv < 3 || nv > 3 * nt) {
    return Status::Error(BodyName(index) + ": vertex count " + std::to_string(nv) +
                         " must be in [3, 3 x " + std::to_string(nt) + " triangles]");
  }
  return Status::Ok();
}

// Metadata ranges, and agreement with the bodies.
Status CheckInfo(const BakedMesh& mesh) {
  const BakedMeshInfo& info = mesh.info;
  auto too_long = [](const std::string& s) { return s.size() > kMaxBakedStringBytes; };
  if (too_long(info.source_file) || too_long(info.source_format)) {
    return Status::Error("metadata: source file and format must be <= 65536 bytes");
  }
  if (!(std::isfinite(info.unit_scale_m) && info.unit_scale_m > 0.0)) {
    return Status::Error("metadata: unit_scale_m must be finite and > 0");
  }
  if (!(std::isfinite(info.hausdorff_error_m) && info.hausdorff_error_m >= 0.0)) {
    return Status::Error("metadata: hausdorff_error_m must be finite and >= 0");
  }
  if (info.input_triangles < 0 || info.boundary_edges < 0 || info.holes_found < 0 ||
      info.holes_filled < 0 || info.holes_filled > info.holes_found ||
      info.self_intersections < 0) {
    return Status::Error(
        "metadata: input_triangles, boundary_edges, holes and self_intersections must be >= 0 "
        "(holes_filled <= holes_found)");
  }
  for (size_t r = 0; r < info.repairs.size(); ++r) {
    const BakeRepair& rep = info.repairs[r];
    if (rep.count < 0 || too_long(rep.kind) || too_long(rep.detail)) {
      return Status::Error("metadata: repair " + std::to_string(r) +
                           " must have count >= 0 and strings <= 65536 bytes");
    }
  }
  // Agreement with the bodies.
  long long triangles = 0, vertices = 0;
  bool closed = true;
  for (const CollisionBody& b : mesh.bodies) {
    triangles += b.mesh.num_triangles();
    vertices += b.mesh.num_vertices();
    closed = closed && b.closed;
  }
  if (info.triangles != triangles || info.vertices != vertices) {
    return Status::Error("metadata: triangles " + std::to_string(info.triangles) +
                         " and vertices " + std::to_string(info.vertices) +
                         " must equal the bodies' totals (" + std::to_string(triangles) + ", " +
                         std::to_string(vertices) + ")");
  }
  if (info.closed != closed) {
    return Status::Error(std::string("metadata: closed must be ") + (closed ? "true" : "false") +
                         " (every body closed or not)");
  }
  if (info.closed && info.boundary_edges != 0) {
    return Status::Error("metadata: boundary_edges must be 0 when closed (got " +
                         std::to_string(info.boundary_edges) + ")");
  }
  if (info.components < static_cast<long long>(mesh.bodies.size())) {
    return Status::Error("metadata: components " + std::to_string(info.components) +
                         " must be >= the number of bodies (" + std::to_string(mesh.bodies.size()) +
                         ")");
  }
  return Status::Ok();
}

Status CheckBodyCount(size_t n) {
  if (n < 1 || n > kMaxBakedBodies) {
    return Status::Error("body count " + std::to_string(n) + " must be in [1, " +
                         std::to_string(kMaxBakedBodies) + "]");
  }
  return Status::Ok();
}

// ---- Serialisation -------------------------------------------------------------------------

void WritePayload(const BakedMesh& mesh, std::string* payload) {
  Writer w(payload);
  // Metadata.
  const BakedMeshInfo& info = mesh.info;
  w.Str(info.source_file);
  w.Str(info.source_format);
  w.F64(info.unit_scale_m);
  w.I32(info.input_triangles);
  w.I32(info.triangles);
  w.I32(info.vertices);
  w.I32(info.components);
  w.I32(info.boundary_edges);
  w.I32(info.holes_found);
  w.I32(info.holes_filled);
  w.I32(info.self_intersections);
  w.U32(info.closed ? 1 : 0);
  w.F64(info.hausdorff_error_m);
  w.U32(static_cast<std::uint32_t>(info.repairs.size()));
  for (const BakeRepair& r : info.repairs) {
    w.Str(r.kind);
    w.I32(r.count);
    w.Str(r.detail);
  }
  // Bodies, in the order of the design note's table.
  for (const CollisionBody& b : mesh.bodies) {
    const TriangleMesh& m = b.mesh;
    w.U32(b.closed ? 1 : 0);
    w.I32(m.num_vertices());
    w.I32(m.num_triangles());
    w.I32(static_cast<std::int32_t>(b.bvh.nodes().size()));
    w.Vec(b.sphere.center_m);
    w.F64(b.sphere.radius_m);
    w.Words(m.vertices_m.data(), 3 * m.vertices_m.size(), 8);
    w.Words(m.triangles.data(), 3 * m.triangles.size(), 4);
    w.Words(m.face_normals.data(), 3 * m.face_normals.size(), 8);
    w.Words(m.vertex_normals.data(), 3 * m.vertex_normals.size(), 8);
    w.Words(m.edge_normals.data(), 3 * m.edge_normals.size(), 8);
    for (const TriangleBvhNode& node : b.bvh.nodes()) {
      w.Vec(node.lower_m);
      w.Vec(node.upper_m);
      w.I32(node.first);
      w.I32(node.count);
    }
    w.Words(b.bvh.triangle_order().data(), b.bvh.triangle_order().size(), 4);
    for (size_t i = 0; i < b.bvh.triangle_order().size(); ++i) {
      w.Vec(b.bvh.triangle_lower_m()[i]);
      w.Vec(b.bvh.triangle_upper_m()[i]);
    }
  }
}

// Parses the metadata; the error names the field.
Status ReadInfo(Reader* r, BakedMeshInfo* info) {
  bool too_long = false;
  auto str = [&](std::string* s, const char* field) -> Status {
    if (r->Str(s, &too_long)) return Status::Ok();
    return Status::Error(std::string("metadata: ") + field +
                         (too_long ? " is longer than 65536 bytes" : ": payload ends inside it"));
  };
  auto ends = [](const char* field) {
    return Status::Error(std::string("metadata: payload ends inside ") + field);
  };
  if (Status s = str(&info->source_file, "source_file"); !s.ok()) return s;
  if (Status s = str(&info->source_format, "source_format"); !s.ok()) return s;
  std::uint32_t closed = 0, repairs = 0;
  if (!r->F64(&info->unit_scale_m) || !r->I32(&info->input_triangles) ||
      !r->I32(&info->triangles) || !r->I32(&info->vertices) || !r->I32(&info->components) ||
      !r->I32(&info->boundary_edges) || !r->I32(&info->holes_found) ||
      !r->I32(&info->holes_filled) || !r->I32(&info->self_intersections) || !r->U32(&closed) ||
      !r->F64(&info->hausdorff_error_m) || !r->U32(&repairs)) {
    return ends("the summary");
  }
  if (closed > 1)
    return Status::Error("metadata: closed must be 0 or 1 (got " + std::to_string(closed) + ")");
  info->closed = closed == 1;
  // Bound the repair count by the bytes left before reserving.
  if (repairs > r->left() / kMinRepairBytes) {
    return Status::Error("metadata: repair count " + std::to_string(repairs) +
                         " needs more bytes than the payload has left (" +
                         std::to_string(r->left()) + ")");
  }
  info->repairs.assign(repairs, BakeRepair{});
  for (BakeRepair& rep : info->repairs) {
    if (Status s = str(&rep.kind, "repair kind"); !s.ok()) return s;
    if (!r->I32(&rep.count)) return ends("a repair count");
    if (Status s = str(&rep.detail, "repair detail"); !s.ok()) return s;
  }
  return Status::Ok();
}

// Parses one body: counts first, checked against the bytes left before anything is allocated;
// then the arrays; then the mesh, the tree (TriangleBvh::Restore) and the sphere are checked.
Status ReadBody(Reader* r, size_t index, CollisionBody* body) {
  const std::string name = BodyName(index);
  std::uint32_t closed = 0;
  std::int32_t nv = 0, nt = 0, nn = 0;
  if (!r->U32(&closed) || !r->I32(&nv) || !r->I32(&nt) || !r->I32(&nn) ||
      !r->Vec(&body->sphere.center_m) || !r->F64(&body->sphere.radius_m)) {
    return Status::Error(name + ": payload ends inside the body header");
  }
  if (closed > 1) {
    return Status::Error(name + ": closed must be 0 or 1 (got " + std::to_string(closed) + ")");
  }
  body->closed = closed == 1;
  if (nt < 1 || nt > kMaxBakedTriangles) {
    return Status::Error(name + ": triangle count " + std::to_string(nt) + " must be in [1, " +
                         std::to_string(kMaxBakedTriangles) + "]");
  }
  if (nv < 3 || static_cast<std::int64_t>(nv) > 3 * static_cast<std::int64_t>(nt)) {
    return Status::Error(name + ": vertex count " + std::to_string(nv) + " must be in [3, 3 x " +
                         std::to_string(nt) + " triangles]");
  }
  if (nn < 1 || static_cast<std::int64_t>(nn) > 2 * static_cast<std::int64_t>(nt) - 1) {
    return Status::Error(name + ": BVH node count " + std::to_string(nn) + " must be in [1, " +
                         std::to_string(2 * static_cast<std::int64_t>(nt) - 1) + "]");
  }
  const std::uint64_t need = BodyBytes(nv, nt, nn) - kBodyFixedBytes;
  if (need > r->left()) {
    return Status::Error(name + ": " + std::to_string(nv) + " vertices, " + std::to_string(nt) +
                         " triangles and " + std::to_string(nn) + " nodes need " +
                         std::to_string(need) + " more bytes, the payload has " +
                         std::to_string(r->left()) + " left");
  }
  // Arrays: all within `need` of the bytes left, so a failure here is a file that changed or
  // could not be read while loading.
  TriangleMesh& m = body->mesh;
  m.vertices_m.resize(nv);
  m.triangles.resize(nt);
  m.face_normals.resize(nt);
  m.vertex_normals.resize(nv);
  m.edge_normals.resize(3 * static_cast<size_t>(nt));
  std::vector<TriangleBvhNode> nodes(nn);
  std::vector<int> order(nt);
  std::vector<Eigen::Vector3d> lower(nt), upper(nt);
  bool read = r->Words(m.vertices_m.data(), 3 * static_cast<std::uint64_t>(nv), 8) &&
              r->Words(m.triangles.data(), 3 * static_cast<std::uint64_t>(nt), 4) &&
              r->Words(m.face_normals.data(), 3 * static_cast<std::uint64_t>(nt), 8) &&
              r->Words(m.vertex_normals.data(), 3 * static_cast<std::uint64_t>(nv), 8) &&
              r->Words(m.edge_normals.data(), 9 * static_cast<std::uint64_t>(nt), 8);
  // Nodes (56-byte records) and boxes (6 doubles per entry) through one buffer each.
  std::vector<unsigned char> records(56 * static_cast<size_t>(nn));
  read = read && r->Raw(records.data(), records.size());
  for (size_t i = 0; read && i < nodes.size(); ++i) {
    const unsigned char* rec = records.data() + 56 * i;
    double d[6];
    std::uint32_t k[2];
    for (int j = 0; j < 6; ++j) d[j] = DecodeF64(rec + 8 * j);
    for (int j = 0; j < 2; ++j) k[j] = DecodeU32(rec + 48 + 4 * j);
    nodes[i].lower_m = Eigen::Vector3d(d[0], d[1], d[2]);
    nodes[i].upper_m = Eigen::Vector3d(d[3], d[4], d[5]);
    std::memcpy(&nodes[i].first, &k[0], 4);
    std::memcpy(&nodes[i].count, &k[1], 4);
  }
  read = read && r->Words(order.data(), nt, 4);
  std::vector<double> boxes(6 * static_cast<size_t>(nt));
  read = read && r->Words(boxes.data(), boxes.size(), 8);
  if (!read) return Status::Error(name + ": read failed inside the arrays (file changed?)");
  for (int i = 0; i < nt; ++i) {
    const double* b = boxes.data() + 6 * static_cast<size_t>(i);
    lower[i] = Eigen::Vector3d(b[0], b[1], b[2]);
    upper[i] = Eigen::Vector3d(b[3], b[4], b[5]);
  }
  boxes = std::vector<double>();
  records = std::vector<unsigned char>();
  // Structure.
  if (Status s = CheckBodyMesh(index, m); !s.ok()) return s;
  if (Status s = TriangleBvh::Restore(m, std::move(nodes), std::move(order), std::move(lower),
                                      std::move(upper), &body->bvh);
      !s.ok()) {
    return Status::Error(name + ": " + s.message());
  }
  return CheckBodySphere(index, *body);
}

}  // namespace

Status ValidateBakedMesh(const BakedMesh& mesh) {
  if (Status s = CheckBodyCount(mesh.bodies.size()); !s.ok()) return s;
  for (size_t i = 0; i < mesh.bodies.size(); ++i) {
    const CollisionBody& b = mesh.bodies[i];
    if (Status s = CheckBodyCounts(i, b.mesh); !s.ok()) return s;
    if (Status s = CheckBodyMesh(i, b.mesh); !s.ok()) return s;
    // The tree, by the same rules a load applies (Restore on copies of its arrays).
    TriangleBvh copy;
    if (Status s = TriangleBvh::Restore(b.mesh, b.bvh.nodes(), b.bvh.triangle_order(),
                                        b.bvh.triangle_lower_m(), b.bvh.triangle_upper_m(), &copy);
        !s.ok()) {
      return Status::Error(BodyName(i) + ": " + s.message());
    }
    if (Status s = CheckBodySphere(i, b); !s.ok()) return s;
  }
  return CheckInfo(mesh);
}

Status SaveBakedMesh(const BakedMesh& mesh, const std::string& path, BakedFileStats* stats) {
  // 1. Only a mesh that would load is written.
  if (Status s = ValidateBakedMesh(mesh); !s.ok()) {
    return Status::Error(path + ": not written: " + s.message());
  }
  // 2. Payload and header in memory.
  std::string payload;
  WritePayload(mesh, &payload);
  if (payload.size() > kMaxBakedPayloadBytes) {
    return Status::Error(path + ": not written: payload of " + std::to_string(payload.size()) +
                         " bytes exceeds the 4 GiB limit");
  }
  const std::uint32_t crc =
      Crc32(reinterpret_cast<const unsigned char*>(payload.data()), payload.size());
  std::string header;
  Writer w(&header);
  header.append(kBakedMeshMagic, sizeof(kBakedMeshMagic));
  w.U32(kBakedMeshFormatVersion);
  w.U32(kBakedMeshHeaderBytes);
  w.U32(mesh.info.bodies_split ? kFlagBodiesSplit : 0u);
  w.U32(static_cast<std::uint32_t>(mesh.bodies.size()));
  w.U64(payload.size());
  w.U32(crc);
  w.U32(0);
  // 3. A new temporary file beside the target ("x": fail rather than reuse an existing name).
  std::FILE* f = nullptr;
  std::string temp;
  std::random_device entropy;
  for (int attempt = 0; attempt < 16 && f == nullptr; ++attempt) {
    temp = path + ".tmp-" + std::to_string(entropy() % 100000000u);
    f = std::fopen(temp.c_str(), "wbx");
    if (f == nullptr && errno != EEXIST) break;
  }
  if (f == nullptr) {
    return Status::Error(path + ": cannot write (" + std::strerror(errno) + ")");
  }
  // 4. Write, close, rename; on any failure remove the temporary file.
  const bool wrote = std::fwrite(header.data(), 1, header.size(), f) == header.size() &&
                     std::fwrite(payload.data(), 1, payload.size(), f) == payload.size() &&
                     std::fflush(f) == 0;
  const int write_errno = errno;
  const bool closed = std::fclose(f) == 0;
  std::error_code ec;
  if (!wrote || !closed) {
    fs::remove(temp, ec);
    return Status::Error(path + ": cannot write (" + std::strerror(wrote ? errno : write_errno) +
                         ")");
  }
  fs::rename(temp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temp, ignored);
    return Status::Error(path + ": cannot write (" + ec.message() + ")");
  }
  if (stats != nullptr) {
    stats->format_version = kBakedMeshFormatVersion;
    stats->bytes = header.size() + payload.size();
    stats->checksum = crc;
  }
  return Status::Ok();
}

Status LoadBakedMesh(const std::string& path, BakedMesh* out, BakedFileStats* stats) {
  auto fail = [&](const std::string& rule) { return Status::Error(path + ": " + rule); };
  // 1. Readable: a regular file that opens (a directory, FIFO or device is refused before
  //    opening, so nothing blocks).
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    return fail(std::string("cannot read (") + std::strerror(EISDIR) + ")");
  }
  if (fs::exists(path, ec) && !fs::is_regular_file(path, ec)) {
    return fail("cannot read (not a regular file)");
  }
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return fail(std::string("cannot read (") + std::strerror(errno) + ")");
  struct Closer {
    std::FILE* f;
    ~Closer() { std::fclose(f); }
  } closer{f};
  const std::uintmax_t file_size = fs::file_size(path, ec);
  if (ec) return fail("cannot read (" + ec.message() + ")");
  // 2. At least a header.
  if (file_size == 0) return fail("empty file (0 bytes), not a Pliant baked mesh");
  if (file_size < kBakedMeshHeaderBytes) {
    return fail("truncated or not a Pliant baked mesh: " + std::to_string(file_size) +
                " bytes, shorter than the " + std::to_string(kBakedMeshHeaderBytes) +
                "-byte header");
  }
  char magic[sizeof(kBakedMeshMagic)];
  Reader hr(f, kBakedMeshHeaderBytes);
  std::uint32_t version = 0, header_size = 0, flags = 0, body_count = 0, crc_stored = 0,
                reserved = 0;
  std::uint64_t payload_size = 0;
  if (!hr.Raw(magic, sizeof(magic)) || !hr.U32(&version) || !hr.U32(&header_size) ||
      !hr.U32(&flags) || !hr.U32(&body_count) || !hr.U64(&payload_size) || !hr.U32(&crc_stored) ||
      !hr.U32(&reserved)) {
    return fail("cannot read the header (" + std::string(std::strerror(errno)) + ")");
  }
  // 3. Magic, then version.
  if (std::memcmp(magic, kBakedMeshMagic, sizeof(kBakedMeshMagic)) != 0) {
    return fail("not a Pliant baked mesh (bad magic: the file must start with \"PLIANTBK\")");
  }
  if (version != kBakedMeshFormatVersion) {
    return fail("format version " + std::to_string(version) +
                " is not supported (this build reads " + std::to_string(kBakedMeshFormatVersion) +
                ")");
  }
  // 4. The other header fields.
  if (header_size != kBakedMeshHeaderBytes) {
    return fail("header size " + std::to_string(header_size) + " must be " +
                std::to_string(kBakedMeshHeaderBytes) + " in format version 1");
  }
  if ((flags & ~kKnownFlags) != 0 || reserved != 0) {
    return fail("header flags " + Hex32(flags) + " and reserved " + Hex32(reserved) +
                " must only use bit 0 and be 0");
  }
  if (Status s = CheckBodyCount(body_count); !s.ok()) return fail(s.message());
  // 5. Sizes against the file.
  if (payload_size > kMaxBakedPayloadBytes) {
    return fail("payload size " + std::to_string(payload_size) + " exceeds the 4 GiB limit");
  }
  const std::uint64_t promised = kBakedMeshHeaderBytes + payload_size;
  if (promised > file_size) {
    return fail("truncated: header promises " + std::to_string(promised) + " bytes, file has " +
                std::to_string(file_size));
  }
  if (promised < file_size) {
    return fail("trailing data: header promises " + std::to_string(promised) + " bytes, file has " +
                std::to_string(file_size));
  }
  // 6. Checksum: a first pass over the payload in chunks (nothing parsed or allocated yet).
  std::uint32_t crc = 0;
  {
    uLong running = crc32(0L, Z_NULL, 0);
    std::vector<unsigned char> chunk(std::min<std::uint64_t>(payload_size, 1u << 20));
    std::uint64_t left = payload_size;
    while (left > 0) {
      const size_t want = static_cast<size_t>(std::min<std::uint64_t>(left, chunk.size()));
      if (std::fread(chunk.data(), 1, want, f) != want) {
        return fail("truncated: header promises " + std::to_string(promised) +
                    " bytes, fewer could be read");
      }
      running = crc32(running, chunk.data(), static_cast<uInt>(want));
      left -= want;
    }
    crc = static_cast<std::uint32_t>(running);
  }
  if (crc != crc_stored) {
    return fail("checksum mismatch: stored " + Hex32(crc_stored) + ", computed " + Hex32(crc));
  }
  // 7. Structure, a second pass: metadata, bodies, nothing after them, metadata against the
  //    bodies. Arrays are read straight into their vectors.
  if (std::fseek(f, static_cast<long>(kBakedMeshHeaderBytes), SEEK_SET) != 0) {
    return fail(std::string("cannot read (") + std::strerror(errno) + ")");
  }
  BakedMesh mesh;
  Reader r(f, payload_size);
  if (Status s = ReadInfo(&r, &mesh.info); !s.ok()) return fail(s.message());
  mesh.info.bodies_split = (flags & kFlagBodiesSplit) != 0;
  // Each body needs at least its fixed part and one triangle's arrays: bound the count first.
  if (body_count > r.left() / BodyBytes(3, 1, 1)) {
    return fail("body count " + std::to_string(body_count) + " needs more bytes than the " +
                std::to_string(r.left()) + " left in the payload");
  }
  mesh.bodies.resize(body_count);
  for (size_t i = 0; i < mesh.bodies.size(); ++i) {
    if (Status s = ReadBody(&r, i, &mesh.bodies[i]); !s.ok()) return fail(s.message());
  }
  if (r.left() != 0) {
    return fail(std::to_string(r.left()) + " bytes after the last body (payload size " +
                std::to_string(payload_size) + ")");
  }
  if (Status s = CheckInfo(mesh); !s.ok()) return fail(s.message());
  // 8. Accept.
  *out = std::move(mesh);
  if (stats != nullptr) {
    stats->format_version = version;
    stats->bytes = file_size;
    stats->checksum = crc;
  }
  return Status::Ok();
}

void AddBodyToSummary(const BakeReport& report, const std::string& detail_prefix,
                      BakedMeshInfo* info) {
  info->triangles += report.triangles;
  info->vertices += report.vertices;
  info->components += report.components;
  info->closed = info->closed && report.closed;
  info->boundary_edges += report.boundary_edges;
  info->holes_found += report.holes_found;
  info->holes_filled += report.holes_filled;
  info->self_intersections += report.self_intersections;
  info->hausdorff_error_m = std::max(info->hausdorff_error_m, report.hausdorff_error_m);
  for (const BakeRepair& r : report.repairs) {
    info->repairs.push_back({r.kind, r.count, detail_prefix + r.detail});
  }
}

}  // namespace pliant::core
