#include "pliant/core/mesh_import.h"

#include "child_process.h"

#include <assimp/config.h>
#include <assimp/importerdesc.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <array>
#include <assimp/Importer.hpp>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <numeric>
#include <string>
#include <system_error>
#include <tuple>
#include <utility>
#include <vector>

namespace pliant::core {
namespace {

// Shortest round-trip text of a double, independent of the C locale.
std::string FormatDouble(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

std::string Lower(std::string s) {
  for (char& c : s) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return s;
}

// The file's format from its extension; STL is binary when its size matches the facet count in its
// header (84 + 50 n bytes), ASCII when it starts with "solid" otherwise.
std::string DetectFormat(const std::string& path, std::uintmax_t size) {
  const std::string ext = Lower(std::filesystem::path(path).extension().string());
  if (ext.empty()) return "unknown";
  if (ext != ".stl") return ext.substr(1);
  std::ifstream in(path, std::ios::binary);
  std::array<char, 84> head{};
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  const std::streamsize got = in.gcount();
  if (got == 84) {
    std::uint32_t n = 0;
    for (int k = 3; k >= 0; --k) n = (n << 8) | static_cast<unsigned char>(head[80 + k]);
    if (size == 84u + 50u * static_cast<std::uintmax_t>(n)) return "stl-binary";
  }
  std::size_t i = 0;
  while (i < static_cast<std::size_t>(got) &&
         (head[i] == ' ' || head[i] == '\t' || head[i] == '\r' || head[i] == '\n')) {
    ++i;
  }
  if (static_cast<std::size_t>(got) >= i + 5 && Lower(std::string(head.data() + i, 5)) == "solid") {
    return "stl-ascii";
  }
  return "stl";
}

// Union-find with path halving and union by size.
class DisjointSets {
 public:
  explicit DisjointSets(int n) : parent_(n), size_(n, 1) {
    std::iota(parent_.begin(), parent_.end(), 0);
  }
  int Find(int x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }
  void Union(int a, int b) {
    a = Find(a);
    b = Find(b);
    if (a == b) return;
    if (size_[a] < size_[b]) std::swap(a, b);
    parent_[b] = a;
    size_[a] += size_[b];
  }

 private:
  std::vector<int> parent_;
  std::vector<int> size_;
};

// A triangle of the flattened scene: global vertex indices and where it came from.
struct SceneTriangle {
  Eigen::Vector3i v;
  int mesh = 0;
  int face = 0;
};

void RecordDrop(int mesh, int face, DroppedTriangleReason reason, MeshImportReport* report) {
  switch (reason) {
    case DroppedTriangleReason::kIndexOutOfRange:
      ++report->dropped_index_out_of_range;
      break;
    case DroppedTriangleReason::kNotTriangle:
      ++report->dropped_not_triangle;
      break;
    case DroppedTriangleReason::kNonFinite:
      ++report->dropped_non_finite;
      break;
    case DroppedTriangleReason::kZeroArea:
      ++report->dropped_zero_area;
      break;
  }
  if (static_cast<int>(report->dropped.size()) < MeshImportReport::kMaxListedDrops) {
    report->dropped.push_back({mesh, face, reason});
  }
}

std::string DropSummary(const MeshImportReport& r) {
  std::string s = std::to_string(r.num_dropped()) + " dropped:";
  const std::pair<int, DroppedTriangleReason> parts[] = {
      {r.dropped_index_out_of_range, DroppedTriangleReason::kIndexOutOfRange},
      {r.dropped_not_triangle, DroppedTriangleReason::kNotTriangle},
      {r.dropped_non_finite, DroppedTriangleReason::kNonFinite},
      {r.dropped_zero_area, DroppedTriangleReason::kZeroArea}};
  bool first = true;
  for (const auto& [count, reason] : parts) {
    if (count == 0) continue;
    s += std::string(first ? " " : ", ") + std::to_string(count) + " " +
         DroppedTriangleReasonName(reason);
    first = false;
  }
  return s;
}

// Removes faces with an out-of-range (or no) index from every mesh of `scene`, in place, before
// post-processing reads them. Bad faces are moved to the end by swapping their index arrays, so the
// mesh still frees every array it allocated.
void RemoveOutOfRangeFaces(aiScene* scene, MeshImportReport* report) {
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    aiMesh* mesh = scene->mMeshes[m];
    if (mesh == nullptr) continue;
    report->faces_read += static_cast<int>(mesh->mNumFaces);
    report->vertices_read += static_cast<int>(mesh->mNumVertices);
    unsigned kept = 0;
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      aiFace& face = mesh->mFaces[f];
      bool good = face.mNumIndices > 0 && face.mIndices != nullptr;
      for (unsigned k = 0; good && k < face.mNumIndices; ++k) {
        good = face.mIndices[k] < mesh->mNumVertices;
      }
      if (!good) {
        RecordDrop(static_cast<int>(m), static_cast<int>(f),
                   DroppedTriangleReason::kIndexOutOfRange, report);
        continue;
      }
      if (kept != f) {
        std::swap(mesh->mFaces[kept].mIndices, face.mIndices);
        std::swap(mesh->mFaces[kept].mNumIndices, face.mNumIndices);
      }
      ++kept;
    }
    mesh->mNumFaces = kept;
  }
}

Eigen::Matrix4d ToEigen(const aiMatrix4x4& a) {
  Eigen::Matrix4d m;
  m << a.a1, a.a2, a.a3, a.a4, a.b1, a.b2, a.b3, a.b4, a.c1, a.c2, a.c3, a.c4, a.d1, a.d2, a.d3,
      a.d4;
  return m;
}

// Flattens the scene graph: every mesh instance placed by its node's accumulated transform, scaled
// to metres, appended to `positions_m`; every face appended to `triangles` or dropped.
void FlattenScene(const aiScene& scene, double scale_m, std::vector<Eigen::Vector3d>* positions_m,
                  std::vector<SceneTriangle>* triangles, MeshImportReport* report) {
  std::vector<std::pair<const aiNode*, Eigen::Matrix4d>> stack;
  if (scene.mRootNode != nullptr) stack.emplace_back(scene.mRootNode, Eigen::Matrix4d::Identity());
  while (!stack.empty()) {
    const auto [node, parent] = stack.back();
    stack.pop_back();
    const Eigen::Matrix4d world = parent * ToEigen(node->mTransformation);
    const Eigen::Matrix3d linear = world.topLeftCorner<3, 3>();
    const Eigen::Vector3d offset = world.topRightCorner<3, 1>();
    const bool mirrored = linear.determinant() < 0.0;
    for (unsigned i = 0; i < node->mNumMeshes; ++i) {
      if (node->mMeshes[i] >= scene.mNumMeshes) continue;
      const int mesh_index = static_cast<int>(node->mMeshes[i]);
      const aiMesh* mesh = scene.mMeshes[mesh_index];
      if (mesh == nullptr || mesh->mVertices == nullptr) continue;
      ++report->mesh_instances;
      report->vertices_after_join += static_cast<int>(mesh->mNumVertices);
      report->triangles_read += static_cast<int>(mesh->mNumFaces);
      // Vertices: node transform, then file units to metres; + 0.0 turns -0 into +0 for welding.
      const int base = static_cast<int>(positions_m->size());
      for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
        const aiVector3D& p = mesh->mVertices[v];
        const Eigen::Vector3d x = linear * Eigen::Vector3d(p.x, p.y, p.z) + offset;
        positions_m->push_back((scale_m * x).array() + 0.0);
      }
      // Faces: triangles kept, points and lines dropped; a mirroring transform flips the winding.
      for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
        const aiFace& face = mesh->mFaces[f];
        if (face.mNumIndices != 3) {
          RecordDrop(mesh_index, static_cast<int>(f), DroppedTriangleReason::kNotTriangle, report);
          continue;
        }
        Eigen::Vector3i t(base + static_cast<int>(face.mIndices[0]),
                          base + static_cast<int>(face.mIndices[1]),
                          base + static_cast<int>(face.mIndices[2]));
        if (mirrored) std::swap(t[1], t[2]);
        triangles->push_back({t, mesh_index, static_cast<int>(f)});
      }
    }
    for (unsigned c = node->mNumChildren; c-- > 0;) {
      if (node->mChildren[c] != nullptr) stack.emplace_back(node->mChildren[c], world);
    }
  }
}

// Welds vertices with bit-identical positions: weld[i] is the smallest index holding the same
// position; non-finite vertices map to themselves (their triangles are dropped).
std::vector<int> WeldIdenticalPositions(const std::vector<Eigen::Vector3d>& positions_m) {
  const int n = static_cast<int>(positions_m.size());
  std::vector<int> weld(n);
  std::iota(weld.begin(), weld.end(), 0);
  std::vector<int> order;
  order.reserve(n);
  for (int i = 0; i < n; ++i) {
    if (positions_m[i].allFinite()) order.push_back(i);
  }
  const auto key = [&](int i) {
    return std::make_tuple(positions_m[i].x(), positions_m[i].y(), positions_m[i].z(), i);
  };
  std::sort(order.begin(), order.end(), [&](int a, int b) { return key(a) < key(b); });
  for (std::size_t k = 1; k < order.size(); ++k) {
    if (positions_m[order[k]] == positions_m[order[k - 1]]) weld[order[k]] = weld[order[k - 1]];
  }
  return weld;
}

Status ImportMeshImpl(const std::string& path, const MeshImportOptions& options,
                      std::vector<TriangleMesh>* out, MeshImportReport* report) {
  // Read without post-processing, so out-of-range faces can be removed before assimp's own steps
  // index with them.
  Assimp::Importer importer;
  importer.SetPropertyInteger(
      AI_CONFIG_PP_RVC_FLAGS,
      aiComponent_NORMALS | aiComponent_TANGENTS_AND_BITANGENTS | aiComponent_COLORS |
          aiComponent_TEXCOORDS | aiComponent_BONEWEIGHTS | aiComponent_ANIMATIONS |
          aiComponent_LIGHTS | aiComponent_CAMERAS | aiComponent_TEXTURES | aiComponent_MATERIALS);
  const aiScene* scene = importer.ReadFile(path, 0);
  if (scene == nullptr) {
    return Status::Error(path + ": cannot read (assimp: " + importer.GetErrorString() + ")");
  }
  // ReadFile records the index of the importer it chose under this property.
  const int importer_index = importer.GetPropertyInteger("importerIndex", -1);
  if (importer_index >= 0) {
    if (const aiImporterDesc* desc = importer.GetImporterInfo(importer_index)) {
      report->importer = desc->mName;
    }
  }
  report->meshes_in_file = static_cast<int>(scene->mNumMeshes);
  if (scene->mNumMeshes == 0) return Status::Error(path + ": no triangles");
  // The importer owns the scene and hands it out as const only; editing its faces in place before
  // ApplyPostProcessing is what the scene allows (it frees every face array it allocated).
  RemoveOutOfRangeFaces(const_cast<aiScene*>(scene), report);

  // Geometry only, polygons to triangles, per-mesh join of identical vertices.
  scene = importer.ApplyPostProcessing(aiProcess_RemoveComponent | aiProcess_Triangulate |
                                       aiProcess_JoinIdenticalVertices);
  if (scene == nullptr) {
    return Status::Error(path + ": cannot read (assimp: " + importer.GetErrorString() + ")");
  }

  // Flatten the scene graph into metres and weld identical positions across meshes.
  std::vector<Eigen::Vector3d> positions_m;
  std::vector<SceneTriangle> candidates;
  FlattenScene(*scene, options.unit_scale_m, &positions_m, &candidates, report);
  const std::vector<int> weld = WeldIdenticalPositions(positions_m);

  // Drop triangles with a non-finite vertex or zero area (the ValidateTriangleMesh rule).
  std::vector<Eigen::Vector3i> kept;
  kept.reserve(candidates.size());
  for (const SceneTriangle& c : candidates) {
    const Eigen::Vector3d& a = positions_m[c.v[0]];
    const Eigen::Vector3d& b = positions_m[c.v[1]];
    const Eigen::Vector3d& d = positions_m[c.v[2]];
    if (!(a.allFinite() && b.allFinite() && d.allFinite())) {
      RecordDrop(c.mesh, c.face, DroppedTriangleReason::kNonFinite, report);
      continue;
    }
    const Eigen::Vector3i w(weld[c.v[0]], weld[c.v[1]], weld[c.v[2]]);
    const double longest2 =
        std::max({(b - a).squaredNorm(), (d - b).squaredNorm(), (a - d).squaredNorm()});
    const double twice_area = (b - a).cross(d - a).norm();
    if (w[0] == w[1] || w[1] == w[2] || w[2] == w[0] || !(twice_area > 1e-14 * longest2)) {
      RecordDrop(c.mesh, c.face, DroppedTriangleReason::kZeroArea, report);
      continue;
    }
    kept.push_back(w);
  }
  if (kept.empty()) {
    if (report->num_dropped() == 0) return Status::Error(path + ": no triangles");
    return Status::Error(path + ": no usable triangles (" + DropSummary(*report) + ")");
  }

  // Group the triangles into bodies: all in one, or connected components by shared vertex,
  // most triangles first (stable, so ties keep file order).
  std::vector<std::vector<int>> groups;
  if (options.bodies == MeshImportOptions::Bodies::kMerge) {
    groups.emplace_back(kept.size());
    std::iota(groups[0].begin(), groups[0].end(), 0);
  } else {
    DisjointSets sets(static_cast<int>(positions_m.size()));
    for (const Eigen::Vector3i& t : kept) {
      sets.Union(t[0], t[1]);
      sets.Union(t[1], t[2]);
    }
    std::vector<int> group_of_root(positions_m.size(), -1);
    for (int t = 0; t < static_cast<int>(kept.size()); ++t) {
      const int root = sets.Find(kept[t][0]);
      if (group_of_root[root] < 0) {
        group_of_root[root] = static_cast<int>(groups.size());
        groups.emplace_back();
      }
      groups[group_of_root[root]].push_back(t);
    }
    std::stable_sort(
        groups.begin(), groups.end(),
        [](const std::vector<int>& a, const std::vector<int>& b) { return a.size() > b.size(); });
  }

  // Build each body with its own compact vertex array (vertices in order of first use).
  std::vector<int> local(positions_m.size(), -1);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  out->reserve(groups.size());
  for (const std::vector<int>& group : groups) {
    std::vector<Eigen::Vector3d> vertices;
    std::vector<Eigen::Vector3i> triangles;
    triangles.reserve(group.size());
    std::vector<int> used;
    for (int t : group) {
      Eigen::Vector3i tri;
      for (int k = 0; k < 3; ++k) {
        const int g = kept[t][k];
        if (local[g] < 0) {
          local[g] = static_cast<int>(vertices.size());
          vertices.push_back(positions_m[g]);
          used.push_back(g);
          lo = lo.cwiseMin(positions_m[g]);
          hi = hi.cwiseMax(positions_m[g]);
        }
        tri[k] = local[g];
      }
      triangles.push_back(tri);
    }
    for (int g : used) local[g] = -1;
    report->triangles += static_cast<int>(triangles.size());
    report->vertices += static_cast<int>(vertices.size());
    report->body_triangles.push_back(static_cast<int>(triangles.size()));
    TriangleMesh mesh;
    const Status s = MakeTriangleMesh(std::move(vertices), std::move(triangles), &mesh);
    if (!s.ok()) return Status::Error(path + ": " + s.message());
    out->push_back(std::move(mesh));
  }
  report->bodies = static_cast<int>(out->size());
  report->bbox_min_m = lo;
  report->bbox_max_m = hi;
  return Status::Ok();
}

}  // namespace

const char* DroppedTriangleReasonName(DroppedTriangleReason reason) {
  switch (reason) {
    case DroppedTriangleReason::kIndexOutOfRange:
      return "index out of range";
    case DroppedTriangleReason::kNotTriangle:
      return "not a triangle";
    case DroppedTriangleReason::kNonFinite:
      return "non-finite vertex";
    case DroppedTriangleReason::kZeroArea:
      return "zero area";
  }
  return "unknown";
}

namespace {

// ---- PLY header screen --------------------------------------------------------------------------

// The header must end within this many bytes (the shipped PLY headers take < 300).
constexpr std::size_t kMaxPlyHeaderBytes = std::size_t{64} << 10;

// Bytes of a PLY scalar type, 0 when the name is not one.
int PlyTypeBytes(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" ||
      t == "float32") {
    return 4;
  }
  if (t == "double" || t == "float64") return 8;
  return 0;
}

bool IsPlyIntegerType(const std::string& t) {
  return PlyTypeBytes(t) > 0 && t != "float" && t != "float32" && t != "double" && t != "float64";
}

std::vector<std::string> Words(const std::string& line) {
  std::vector<std::string> words;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
    if (i > start) words.push_back(line.substr(start, i - start));
  }
  return words;
}

// Checks the header of the PLY file at `path` (`size` bytes) before assimp reads it: assimp 5.2
// loops forever on a header without end_header (ASCII), crashes or hangs on one in a binary file,
// and allocates an element count before it sees the file cannot hold it (issue 14, items 3-5).
// Not a PLY reader: the body is left to assimp, in its child process.
Status ScreenPlyHeader(const std::string& path, std::uintmax_t size) {
  const auto bad = [&](const std::string& rule) {
    return Status::Error(path + ": not a valid PLY file (" + rule + ")");
  };
  std::ifstream in(path, std::ios::binary);
  std::string head(static_cast<std::size_t>(std::min<std::uintmax_t>(size, kMaxPlyHeaderBytes)),
                   '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(std::max<std::streamsize>(in.gcount(), 0)));

  struct Element {
    std::string name;
    std::uint64_t count = 0;
    std::uint64_t min_binary_bytes = 0;  // scalar sizes + list count sizes
    std::uint64_t values = 0;            // properties (a list counts its length value only)
  };
  std::vector<Element> elements;
  std::string format;
  std::size_t pos = 0;
  int line_number = 0;
  bool ended = false;
  while (pos < head.size()) {
    const std::size_t nl = head.find('\n', pos);
    if (nl == std::string::npos) break;
    const std::string line = head.substr(pos, nl - pos);
    pos = nl + 1;
    ++line_number;
    const std::vector<std::string> w = Words(line);
    const std::string at = "header line " + std::to_string(line_number) + ": ";
    if (line_number == 1) {
      if (w.size() != 1 || w[0] != "ply") return bad("it does not start with the line \"ply\"");
      continue;
    }
    if (w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") {
      ended = true;
      break;
    }
    if (w[0] == "format") {
      if (w.size() != 3 || (w[1] != "ascii" && w[1] != "binary_little_endian" &&
                            w[1] != "binary_big_endian")) {
        return bad(at +
                   "the format must be ascii, binary_little_endian or binary_big_endian "
                   "followed by a version");
      }
      format = w[1];
    } else if (w[0] == "element") {
      if (w.size() != 3) return bad(at + "an element line is \"element NAME COUNT\"");
      const std::string& c = w[2];
      std::uint64_t count = 0;
      const auto [end, ec] = std::from_chars(c.data(), c.data() + c.size(), count);
      if (ec != std::errc() || end != c.data() + c.size() ||
          count > static_cast<std::uint64_t>(std::numeric_limits<std::int32_t>::max())) {
        return bad(at + "the count of element " + w[1] +
                   " must be an integer from 0 to 2147483647 (got " + (std::all_of(c.begin(), c.end(), [](char ch) { return ch >= 0x21 && ch <= 0x7e; }) ? c.substr(0, 40) : std::string("not text")) + ")");
      }
      elements.push_back({w[1], count, 0, 0});
    } else if (w[0] == "property") {
      if (elements.empty()) return bad(at + "a property comes before any element");
      Element& e = elements.back();
      if (w.size() >= 2 && w[1] == "list") {
        if (w.size() != 5 || PlyTypeBytes(w[3]) == 0) {
          return bad(at + "a list property is \"property list COUNT_TYPE VALUE_TYPE NAME\"");
        }
        if (!IsPlyIntegerType(w[2])) {
          return bad(at + "the count type of list " + w[4] + " must be an integer type (got " +
                     w[2] + ")");
        }
        e.min_binary_bytes += static_cast<std::uint64_t>(PlyTypeBytes(w[2]));
      } else {
        if (w.size() != 3 || PlyTypeBytes(w[1]) == 0) {
          return bad(at + "a property is \"property TYPE NAME\" with a PLY type (char, uchar, "
                          "short, ushort, int, uint, float, double or their sized names)");
        }
        e.min_binary_bytes += static_cast<std::uint64_t>(PlyTypeBytes(w[1]));
      }
      ++e.values;
    } else {
      const bool text = std::all_of(w[0].begin(), w[0].end(),
                                    [](char c) { return c >= 0x21 && c <= 0x7e; });
      return bad(at + (text ? "unknown keyword \"" + w[0].substr(0, 40) + "\""
                            : std::string("a line that is not text")));
    }
  }
  if (!ended) {
    return bad(size > kMaxPlyHeaderBytes
                   ? "no end_header line within its first 64 KiB"
                   : "its header has no end_header line");
  }
  if (format.empty()) return bad("its header has no format line");
  // The least room each element needs: binary, its fixed sizes; ASCII, one character and one
  // separator per value (the last value of the file may lack its newline).
  const std::uint64_t body = size - pos;
  std::uint64_t need = 0;
  for (const Element& e : elements) {
    const std::uint64_t per = format == "ascii" ? 2 * e.values : e.min_binary_bytes;
    if (per > 0 && e.count > (std::numeric_limits<std::uint64_t>::max() - need) / per) {
      return bad("element " + e.name + " declares more entries than any file can hold");
    }
    need += per * e.count;
    const std::uint64_t slack = format == "ascii" ? 1 : 0;
    if (need > body + slack) {
      return bad("element " + e.name + " declares " + std::to_string(e.count) +
                 " entries, which need at least " + std::to_string(per * e.count) +
                 " bytes, but the file has " + std::to_string(body) + " bytes after its header");
    }
  }
  return Status::Ok();
}

bool LooksLikePly(const std::string& path, const std::string& format) {
  if (format == "ply") return true;
  std::ifstream in(path, std::ios::binary);
  char magic[4] = {};
  in.read(magic, 4);
  return in.gcount() == 4 && magic[0] == 'p' && magic[1] == 'l' && magic[2] == 'y' &&
         (magic[3] == '\n' || magic[3] == '\r');
}

// ---- The answer of the import child --------------------------------------------------------------

// Little-endian fixed-width fields of the child's answer; the reader checks every length.
class AnswerWriter {
 public:
  void Int(std::int64_t v) { Raw(&v, sizeof(v)); }
  void Double(double v) { Raw(&v, sizeof(v)); }
  void String(const std::string& s) {
    Int(static_cast<std::int64_t>(s.size()));
    bytes_.append(s);
  }
  void Raw(const void* p, std::size_t n) { bytes_.append(static_cast<const char*>(p), n); }
  std::string Take() { return std::move(bytes_); }

 private:
  std::string bytes_;
};

class AnswerReader {
 public:
  explicit AnswerReader(const std::string& bytes) : bytes_(bytes) {}
  bool Int(std::int64_t* v) { return Raw(v, sizeof(*v)); }
  // An int in [lo, hi].
  bool Int(std::int64_t lo, std::int64_t hi, int* v) {
    std::int64_t x = 0;
    if (!Int(&x) || x < lo || x > hi) return false;
    *v = static_cast<int>(x);
    return true;
  }
  bool Double(double* v) { return Raw(v, sizeof(*v)); }
  bool String(std::string* s) {
    std::int64_t n = 0;
    if (!Int(&n) || n < 0 || static_cast<std::uint64_t>(n) > bytes_.size() - pos_) return false;
    s->assign(bytes_, pos_, static_cast<std::size_t>(n));
    pos_ += static_cast<std::size_t>(n);
    return true;
  }
  bool Raw(void* p, std::size_t n) {
    if (n > bytes_.size() - pos_) return false;
    std::memcpy(p, bytes_.data() + pos_, n);
    pos_ += n;
    return true;
  }
  std::size_t left() const { return bytes_.size() - pos_; }

 private:
  const std::string& bytes_;
  std::size_t pos_ = 0;
};

constexpr std::int64_t kAnswerMagic = 0x31574e4154494c50;  // "PLITANW1"
constexpr std::int64_t kMaxCount = std::numeric_limits<std::int32_t>::max();

std::string EncodeAnswer(const Status& status, const MeshImportReport& r,
                         const std::vector<TriangleMesh>& meshes) {
  AnswerWriter w;
  w.Int(kAnswerMagic);
  w.String(status.message());
  w.String(r.source_format);
  w.String(r.importer);
  for (int v : {r.meshes_in_file, r.mesh_instances, r.faces_read, r.vertices_read,
                r.triangles_read, r.vertices_after_join, r.triangles, r.vertices, r.bodies,
                r.dropped_index_out_of_range, r.dropped_not_triangle, r.dropped_non_finite,
                r.dropped_zero_area}) {
    w.Int(v);
  }
  w.Int(static_cast<std::int64_t>(r.body_triangles.size()));
  for (int t : r.body_triangles) w.Int(t);
  for (int k = 0; k < 3; ++k) w.Double(r.bbox_min_m[k]);
  for (int k = 0; k < 3; ++k) w.Double(r.bbox_max_m[k]);
  w.Int(static_cast<std::int64_t>(r.dropped.size()));
  for (const DroppedTriangle& d : r.dropped) {
    w.Int(d.mesh);
    w.Int(d.face);
    w.Int(static_cast<std::int64_t>(d.reason));
  }
  w.Int(static_cast<std::int64_t>(meshes.size()));
  for (const TriangleMesh& m : meshes) {
    w.Int(m.num_vertices());
    w.Int(m.num_triangles());
    for (const Eigen::Vector3d& v : m.vertices_m) w.Raw(v.data(), 3 * sizeof(double));
    for (const Eigen::Vector3i& t : m.triangles) {
      for (int k = 0; k < 3; ++k) w.Int(t[k]);
    }
  }
  return w.Take();
}

// Decodes the child's answer into `out` and `report`, checking every count against the bytes
// left, and rebuilds each mesh with MakeTriangleMesh (which validates it and computes its normals
// as the child did). A status the child failed with is returned as it is.
Status DecodeAnswer(const std::string& path, const std::string& bytes,
                    std::vector<TriangleMesh>* out, MeshImportReport* r) {
  const Status malformed = Status::Error(path + ": cannot read (the mesh importer's answer is "
                                                "malformed)");
  AnswerReader in(bytes);
  std::int64_t magic = 0;
  std::string message;
  if (!in.Int(&magic) || magic != kAnswerMagic || !in.String(&message)) return malformed;
  if (!message.empty()) return Status::Error(message);
  if (!in.String(&r->source_format) || !in.String(&r->importer)) return malformed;
  for (int* v : {&r->meshes_in_file, &r->mesh_instances, &r->faces_read, &r->vertices_read,
                 &r->triangles_read, &r->vertices_after_join, &r->triangles, &r->vertices,
                 &r->bodies, &r->dropped_index_out_of_range, &r->dropped_not_triangle,
                 &r->dropped_non_finite, &r->dropped_zero_area}) {
    if (!in.Int(0, kMaxCount, v)) return malformed;
  }
  int n = 0;
  if (!in.Int(0, static_cast<std::int64_t>(in.left() / 8), &n)) return malformed;
  r->body_triangles.resize(static_cast<std::size_t>(n));
  for (int& t : r->body_triangles) {
    if (!in.Int(0, kMaxCount, &t)) return malformed;
  }
  for (int k = 0; k < 3; ++k) {
    if (!in.Double(&r->bbox_min_m[k])) return malformed;
  }
  for (int k = 0; k < 3; ++k) {
    if (!in.Double(&r->bbox_max_m[k])) return malformed;
  }
  if (!in.Int(0, MeshImportReport::kMaxListedDrops, &n)) return malformed;
  r->dropped.resize(static_cast<std::size_t>(n));
  for (DroppedTriangle& d : r->dropped) {
    int reason = 0;
    if (!in.Int(0, kMaxCount, &d.mesh) || !in.Int(0, kMaxCount, &d.face) ||
        !in.Int(0, static_cast<int>(DroppedTriangleReason::kZeroArea), &reason)) {
      return malformed;
    }
    d.reason = static_cast<DroppedTriangleReason>(reason);
  }
  int bodies = 0;
  if (!in.Int(0, static_cast<std::int64_t>(in.left() / 16), &bodies)) return malformed;
  out->reserve(static_cast<std::size_t>(bodies));
  for (int b = 0; b < bodies; ++b) {
    int nv = 0;
    int nt = 0;
    if (!in.Int(0, static_cast<std::int64_t>(in.left() / 24), &nv) ||
        !in.Int(0, static_cast<std::int64_t>(in.left() / 24), &nt) ||
        in.left() < 24 * static_cast<std::size_t>(nv) + 24 * static_cast<std::size_t>(nt)) {
      return malformed;
    }
    std::vector<Eigen::Vector3d> vertices(static_cast<std::size_t>(nv));
    for (Eigen::Vector3d& v : vertices) in.Raw(v.data(), 3 * sizeof(double));
    std::vector<Eigen::Vector3i> triangles(static_cast<std::size_t>(nt));
    for (Eigen::Vector3i& t : triangles) {
      for (int k = 0; k < 3; ++k) {
        if (!in.Int(0, nv - 1, &t[k])) return malformed;
      }
    }
    TriangleMesh mesh;
    if (Status s = MakeTriangleMesh(std::move(vertices), std::move(triangles), &mesh); !s.ok()) {
      return Status::Error(path + ": " + s.message());
    }
    out->push_back(std::move(mesh));
  }
  if (in.left() != 0 || bodies != r->bodies) return malformed;
  return Status::Ok();
}

// ImportMeshImpl with every exception turned into a status; `*out_of_memory` tells an allocation
// failure apart (assimp reports one of its own as "std::bad_alloc").
Status ImportInProcess(const std::string& path, const MeshImportOptions& options,
                       std::vector<TriangleMesh>* out, MeshImportReport* r, bool* out_of_memory) {
  *out_of_memory = false;
  Status status;
  try {
    status = ImportMeshImpl(path, options, out, r);
  } catch (const std::bad_alloc&) {
    *out_of_memory = true;
    status = Status::Error(path + ": cannot read (out of memory)");
  } catch (const std::exception& e) {
    status = Status::Error(path + ": cannot read (" + std::string(e.what()) + ")");
  } catch (...) {
    status = Status::Error(path + ": cannot read (unknown error)");
  }
  if (!status.ok() && status.message().find("bad_alloc") != std::string::npos) {
    *out_of_memory = true;
  }
  if (!status.ok()) out->clear();
  return status;
}

// Runs assimp once in this process on three tiny built-in meshes (trusted input), so that the
// import children forked later inherit its resolved symbols and touched pages instead of each
// paying for them: measured 250 ms of a 290 ms isolated import of a 5,588-triangle OBJ before.
// Once per process: a function-local static's initializer runs exactly once (core holds no
// thread primitives of its own).
void WarmImporterOnce() {
  static const bool warmed = [] {
    static const char kStl[] =
        "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
        "endloop\nendfacet\nendsolid t\n";
    static const char kObj[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    static const char kPly[] =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    const std::pair<const char*, const char*> meshes[] = {{kStl, "stl"}, {kObj, "obj"}, {kPly, "ply"}};
    for (const auto& [text, hint] : meshes) {
      try {
        Assimp::Importer importer;
        if (importer.ReadFileFromMemory(text, std::strlen(text), 0, hint) != nullptr) {
          importer.ApplyPostProcessing(aiProcess_RemoveComponent | aiProcess_Triangulate |
                                       aiProcess_JoinIdenticalVertices);
        }
      } catch (...) {
        // A warm-up only: the real import reports its own errors.
      }
    }
    return true;
  }();
  (void)warmed;
}

}  // namespace

Status ImportMesh(const std::string& path, const MeshImportOptions& options,
                  std::vector<TriangleMesh>* out, MeshImportReport* report) {
  if (out == nullptr) return Status::Error("mesh import: out must not be null");
  out->clear();
  MeshImportReport local_report;
  MeshImportReport* r = report != nullptr ? report : &local_report;
  *r = MeshImportReport();

  // Options.
  if (!(std::isfinite(options.unit_scale_m) && options.unit_scale_m > 0.0)) {
    return Status::Error("mesh import: unit_scale_m must be a finite number > 0 (got " +
                         FormatDouble(options.unit_scale_m) + ")");
  }
  const MeshImportSandbox& box = options.sandbox;
  if (!(std::isfinite(box.wall_limit_s) && box.wall_limit_s > 0.0 &&
        std::isfinite(box.cpu_limit_s) && box.cpu_limit_s > 0.0 && box.memory_limit_bytes >= 0)) {
    return Status::Error(
        "mesh import: sandbox wall_limit_s and cpu_limit_s must be finite numbers > 0 and "
        "memory_limit_bytes >= 0");
  }

  // The file must be a non-empty regular file; assimp's messages for the other cases are vague.
  std::error_code ec;
  const std::filesystem::file_status st = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(st)) {
    return Status::Error(path + ": cannot read (no such file)");
  }
  if (std::filesystem::is_directory(st)) {
    return Status::Error(path + ": cannot read (a directory, not a file)");
  }
  if (!std::filesystem::is_regular_file(st)) {
    return Status::Error(path + ": cannot read (not a regular file)");
  }
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) return Status::Error(path + ": cannot read (" + ec.message() + ")");
  if (size == 0) return Status::Error(path + ": cannot read (empty file)");
  r->source_format = DetectFormat(path, size);
  if (box.screen_headers && LooksLikePly(path, r->source_format)) {
    if (Status s = ScreenPlyHeader(path, size); !s.ok()) return s;
  }

  if (!box.isolate) {
    bool out_of_memory = false;
    return ImportInProcess(path, options, out, r, &out_of_memory);
  }

  WarmImporterOnce();
  internal::ChildLimits limits;
  limits.wall_s = box.wall_limit_s;
  limits.cpu_s = box.cpu_limit_s;
  const std::int64_t scaled = size > static_cast<std::uintmax_t>(kMaxCount) * 64
                                  ? std::numeric_limits<std::int64_t>::max() / 2
                                  : static_cast<std::int64_t>(size) * 64;
  limits.memory_bytes = box.memory_limit_bytes > 0
                            ? box.memory_limit_bytes
                            : std::max<std::int64_t>(std::int64_t{1} << 30, scaled);
  limits.max_answer_bytes = limits.memory_bytes;
  std::string answer;
  const Status child = internal::RunInChildProcess(
      limits,
      [&](std::string* a) {
        std::vector<TriangleMesh> meshes;
        MeshImportReport child_report;
        child_report.source_format = r->source_format;
        bool out_of_memory = false;
        const Status s = ImportInProcess(path, options, &meshes, &child_report, &out_of_memory);
        if (out_of_memory) return false;
        *a = EncodeAnswer(s, child_report, meshes);
        return true;
      },
      &answer);
  if (!child.ok()) {
    const std::string format = r->source_format;
    *r = MeshImportReport();
    r->source_format = format;
    return Status::Error(path + ": cannot read (the mesh importer " + child.message() + ")");
  }
  const Status s = DecodeAnswer(path, answer, out, r);
  if (!s.ok()) out->clear();
  return s;
}

}  // namespace pliant::core
