// The summary of a baked file recomputed from its bodies (baked_mesh.h, CheckBakedMeshSummary).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "pliant/core/baked_mesh.h"
#include "pliant/core/mesh_bake.h"

namespace pliant::core {
namespace {

// What the edges of one body give.
struct BodyEdges {
  bool manifold = true;     // every edge of one or two faces, two faces in opposite directions
  std::string why;          // when not manifold: the first offending edge
  int components = 0;       // edge-connected components
  int boundary_edges = 0;   // edges of one face
  int boundary_cycles = 0;  // cycles of boundary edges; -1 when a vertex starts two of them
};

// Union-find over triangles, with path halving.
int Find(std::vector<int>* parent, int i) {
  while ((*parent)[i] != i) {
    (*parent)[i] = (*parent)[(*parent)[i]];
    i = (*parent)[i];
  }
  return i;
}

// Sorts the 3 T directed edges of `mesh` by their vertex pair; each pair then holds one face (a
// boundary edge) or two in opposite directions (an interior edge joining two faces). Boundary
// edges, reversed, are the border halfedges; each border vertex starts exactly one of them on a
// manifold surface, so following them counts the cycles.
BodyEdges CountEdges(const TriangleMesh& mesh) {
  BodyEdges r;
  const int nt = mesh.num_triangles();
  struct Edge {
    std::uint64_t key;  // min << 32 | max
    int from, to, face;
  };
  std::vector<Edge> edges;
  edges.reserve(3 * static_cast<size_t>(nt));
  for (int t = 0; t < nt; ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    for (int k = 0; k < 3; ++k) {
      const int a = tri[k], b = tri[(k + 1) % 3];
      const auto lo = static_cast<std::uint64_t>(std::min(a, b));
      const auto hi = static_cast<std::uint64_t>(std::max(a, b));
      edges.push_back({lo << 32 | hi, a, b, t});
    }
  }
  std::sort(edges.begin(), edges.end(), [](const Edge& x, const Edge& y) {
    return x.key != y.key ? x.key < y.key : x.face < y.face;
  });
  std::vector<int> parent(nt);
  std::iota(parent.begin(), parent.end(), 0);
  // Border halfedges (from -> to), by start vertex.
  std::vector<std::pair<int, int>> border;
  for (size_t i = 0; i < edges.size();) {
    size_t j = i + 1;
    while (j < edges.size() && edges[j].key == edges[i].key) ++j;
    const Edge& e = edges[i];
    if (j - i == 1) {
      ++r.boundary_edges;
      border.emplace_back(e.to, e.from);
    } else if (j - i == 2 && edges[i + 1].from == e.to && edges[i + 1].to == e.from) {
      const int a = Find(&parent, e.face), b = Find(&parent, edges[i + 1].face);
      if (a != b) parent[a] = b;
    } else if (r.manifold) {
      r.manifold = false;
      r.why = "edge (" + std::to_string(e.from) + ", " + std::to_string(e.to) + ") of triangle " +
              std::to_string(e.face) + " is used by " + std::to_string(j - i) +
              (j - i == 2 ? " faces in the same direction" : " faces");
    }
    i = j;
  }
  for (int t = 0; t < nt; ++t) r.components += Find(&parent, t) == t ? 1 : 0;
  // Cycles: each border halfedge is followed by the one starting at its end.
  std::sort(border.begin(), border.end());
  for (size_t i = 1; i < border.size(); ++i) {
    if (border[i].first == border[i - 1].first) {
      r.boundary_cycles = -1;
      return r;
    }
  }
  std::vector<char> seen(border.size(), 0);
  auto next = [&](int v) -> long {
    const auto it = std::lower_bound(border.begin(), border.end(), std::make_pair(v, -1));
    return it != border.end() && it->first == v ? it - border.begin() : -1;
  };
  for (size_t i = 0; i < border.size(); ++i) {
    if (seen[i]) continue;
    ++r.boundary_cycles;
    for (long h = static_cast<long>(i); h >= 0 && !seen[h]; h = next(border[h].second)) {
      seen[h] = 1;
    }
  }
  return r;
}

std::string Text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

}  // namespace

void CheckBakedMeshSummary(const BakedMesh& mesh, BakedSummaryCheck* out) {
  *out = BakedSummaryCheck{};
  const BakedMeshInfo& info = mesh.info;
  auto mismatch = [&](const std::string& field, const std::string& stored,
                      const std::string& recomputed, const std::string& rule) {
    out->mismatches.push_back({field, stored, recomputed, rule});
  };
  // 1. Repairs the rules use, summed over bodies (a split bake lists each body's own).
  long long removed = 0, simplified = 0, fill_holes = 0, holes_accounted = 0;
  bool simplify = false, debris = false;
  for (const BakeRepair& r : info.repairs) {
    if (r.kind == "remove_collapsed_faces" || r.kind == "remove_duplicate_faces" ||
        r.kind == "remove_degenerate_faces") {
      removed += r.count;
    } else if (r.kind == "simplify") {
      simplify = true;
      simplified += r.count;
    } else if (r.kind == "remove_debris") {
      debris = true;
    } else if (r.kind == "fill_holes") {
      fill_holes += r.count;
      holes_accounted += r.count;
    } else if (r.kind == "holes_left_too_large" || r.kind == "holes_left_on_sheet" ||
               r.kind == "holes_fill_failed") {
      holes_accounted += r.count;
    }
  }
  // 2. The edges of every body.
  long long components = 0, boundary_edges = 0, cycles = 0;
  bool all_manifold = true, cycles_known = true;
  std::vector<BodyEdges> bodies;
  bodies.reserve(mesh.bodies.size());
  for (size_t i = 0; i < mesh.bodies.size(); ++i) {
    bodies.push_back(CountEdges(mesh.bodies[i].mesh));
    const BodyEdges& e = bodies.back();
    if (!e.manifold) {
      all_manifold = false;
      mismatch("body " + std::to_string(i), "", "not a manifold, consistently oriented surface",
               e.why);
      continue;
    }
    components += e.components;
    boundary_edges += e.boundary_edges;
    if (e.boundary_cycles < 0) cycles_known = false;
    cycles += e.boundary_cycles;
  }
  // 3. The fields, in the file's order.
  // input_triangles: the triangles import kept; the bake removes faces (counted by the repairs,
  // debris by component only) and adds them only by filling holes.
  const long long kept = info.triangles + removed + simplified;
  if (info.holes_filled == 0) {
    const bool exact = !debris;
    if (exact ? info.input_triangles != kept : info.input_triangles < kept) {
      mismatch("input_triangles", std::to_string(info.input_triangles),
               (exact ? "" : ">= ") + std::to_string(kept),
               std::to_string(info.triangles) + " triangles + " +
                   std::to_string(removed + simplified) +
                   " removed by the counted repairs, no hole filled" +
                   (exact ? ", no debris" : " (plus debris triangles)"));
    }
  } else if (all_manifold && info.input_triangles < removed + components) {
    mismatch("input_triangles", std::to_string(info.input_triangles),
             ">= " + std::to_string(removed + components),
             std::to_string(removed) + " removed by the counted repairs + 1 per component");
  }
  out->bounded.push_back("input_triangles");
  if (all_manifold) {
    if (info.components != components) {
      mismatch("components", std::to_string(info.components), std::to_string(components),
               "edge-connected components of the bodies");
    }
    if (info.boundary_edges != boundary_edges) {
      mismatch("boundary_edges", std::to_string(info.boundary_edges),
               std::to_string(boundary_edges), "edges of one face in the bodies");
    }
    out->recomputed.push_back("components");
    out->recomputed.push_back("boundary_edges");
  }
  for (size_t i = 0; i < mesh.bodies.size(); ++i) {
    if (!bodies[i].manifold) continue;
    const bool closed = bodies[i].boundary_edges == 0;
    if (mesh.bodies[i].closed != closed) {
      mismatch("closed (body " + std::to_string(i) + ")",
               mesh.bodies[i].closed ? "true" : "false", closed ? "true" : "false",
               std::to_string(bodies[i].boundary_edges) + " boundary edges");
    }
  }
  out->recomputed.push_back("closed");
  // Holes: those found and not filled are the boundary cycles left.
  if (info.holes_found < holes_accounted) {
    mismatch("holes_found", std::to_string(info.holes_found),
             ">= " + std::to_string(holes_accounted), "holes counted by the hole repairs");
  }
  if (all_manifold && cycles_known) {
    const long long open = static_cast<long long>(info.holes_found) - info.holes_filled;
    if (open != cycles) {
      mismatch("holes_found - holes_filled", std::to_string(open), std::to_string(cycles),
               "boundary cycles of the bodies (holes left open)");
    }
    out->recomputed.push_back("holes_found - holes_filled");
  } else {
    out->not_checked.push_back(
        "holes_found - holes_filled: a vertex starts two boundary cycles, they cannot be told "
        "apart without the bake's halfedges");
  }
  if (info.holes_filled != fill_holes) {
    mismatch("holes_filled", std::to_string(info.holes_filled), std::to_string(fill_holes),
             "sum of the \"fill_holes\" repair counts");
  }
  out->recomputed.push_back("holes_filled");
  // Self-intersections: counted by the bake before simplifying, so comparable only without it.
  if (simplify) {
    out->not_checked.push_back(
        "self_intersections: counted before simplification, the stored bodies are simplified");
  } else if (all_manifold) {
    long long pairs = 0;
    std::string failed;
    for (size_t i = 0; i < mesh.bodies.size() && failed.empty(); ++i) {
      int n = 0;
      if (Status s = CountSelfIntersections(mesh.bodies[i].mesh, &n); !s.ok()) {
        failed = "body " + std::to_string(i) + ": " + s.message();
      }
      pairs += n;
    }
    if (!failed.empty()) {
      mismatch("self_intersections", std::to_string(info.self_intersections), "not countable",
               failed);
    } else if (info.self_intersections != pairs) {
      mismatch("self_intersections", std::to_string(info.self_intersections),
               std::to_string(pairs), "intersecting face pairs of the bodies (CGAL, as the bake)");
    }
    out->recomputed.push_back("self_intersections");
  }
  // Hausdorff distance: added only by simplification.
  if (!simplify) {
    if (info.hausdorff_error_m != 0.0) {
      mismatch("hausdorff_error_m", Text(info.hausdorff_error_m), "0",
               "no \"simplify\" repair: nothing was simplified");
    }
    out->recomputed.push_back("hausdorff_error_m");
  } else {
    out->not_checked.push_back(
        "hausdorff_error_m: needs the mesh before simplification, which the file does not hold");
  }
  out->not_checked.push_back("source_file, source_format, unit_scale_m: choices at import");
}

}  // namespace pliant::core
