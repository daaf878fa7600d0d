#pragma once
/// \file baked_mesh.h
/// The baked mesh file (`pliant bake --out FILE`): the collision bodies of one imported and baked
/// mesh file, with their normals, BVHs and bounding spheres, saved so that a run loads them
/// without importing, repairing or building anything, and a summary of the bake for
/// `pliant bake --verify`.
///
/// Design note. What: a versioned little-endian binary file, a fixed 40-byte header followed by
/// one payload that a CRC-32 (zlib's, ISO 3309 / ITU-T V.42 polynomial) covers:
///
/// | offset | bytes | field                                                                     |
/// |-------:|------:|---------------------------------------------------------------------------|
/// | 0      | 8     | magic "PLIANTBK"                                                          |
/// | 8      | 4     | u32 format version (kBakedMeshFormatVersion = 1)                          |
/// | 12     | 4     | u32 header size (40)                                                      |
/// | 16     | 4     | u32 flags: bit 0 = bodies split into connected components; others 0      |
/// | 20     | 4     | u32 body count B, 1..kMaxBakedBodies                                      |
/// | 24     | 8     | u64 payload size P (file size = 40 + P), <= kMaxBakedPayloadBytes         |
/// | 32     | 4     | u32 CRC-32 of the P payload bytes                                         |
/// | 36     | 4     | u32 reserved, 0                                                           |
/// | 40     | ...   | payload: metadata, then B bodies                                          |
///
/// Metadata (str = u32 byte length <= kMaxBakedStringBytes, then the bytes, no terminator):
/// str source_file, str source_format, f64 unit_scale_m, i32 input_triangles, i32 triangles,
/// i32 vertices, i32 components, i32 boundary_edges, i32 holes_found, i32 holes_filled,
/// i32 self_intersections, u32 closed (0/1), f64 hausdorff_error_m, u32 repair count R, then R x
/// (str kind, i32 count, str detail).
///
/// Body (V vertices, T triangles, N BVH nodes; 48 + 48 V + 160 T + 56 N bytes):
///
/// | bytes  | field                                                                           |
/// |-------:|---------------------------------------------------------------------------------|
/// | 4      | u32 closed (0/1)                                                                |
/// | 12     | i32 V (>= 3), i32 T (1..kMaxBakedTriangles), i32 N (1..2T-1)                    |
/// | 32     | f64 x 4 bounding sphere: centre x, y, z (m), radius (m)                         |
/// | 24 V   | f64 x 3 vertices (m)                                                            |
/// | 12 T   | i32 x 3 triangles (vertex indices, counter-clockwise from outside)              |
/// | 24 T   | f64 x 3 unit face normals                                                       |
/// | 24 V   | f64 x 3 unit vertex pseudo-normals (zero for a vertex no triangle uses)         |
/// | 72 T   | f64 x 3 unit edge pseudo-normals, 3 per triangle (triangle_mesh.h order)        |
/// | 56 N   | BVH nodes: f64 x 3 lower, f64 x 3 upper (m), i32 first, i32 count               |
/// | 4 T    | i32 BVH triangle order                                                          |
/// | 48 T   | f64 x 6 BVH triangle boxes in order: lower x, y, z, upper x, y, z (m)           |
///
/// Why: a run must get exactly the collision model the bake validated, and loading must never
/// trust the file. Everything a query reads is stored, normals and the tree too, bit for bit, so a
/// loaded body answers every query bit-identically to the body that was saved, on any build: a
/// rebuilt tree would depend on the loading build's std::nth_element (ties between equal
/// centroids) and recomputed normals on its floating-point code, and the determinism rule
/// (DESIGN.md) wants neither. A load is two sequential passes (CRC, then parse straight into the
/// arrays) and O(V + T) checks, with no sort and no tree build. Measured for the 218k-triangle
/// vasculature (47 MB file) on the 2-core development VM under load: load 0.74-0.86 s against
/// 0.29-0.45 s (ComputeMeshNormals) + 0.25-0.34 s (TriangleBvh::Build) to recompute; both are
/// dominated there by first-touch page faults (an fread of 47 MB into fresh memory takes
/// 0.30-0.40 s, into touched memory 5-13 ms), so the load is not faster on that machine, only
/// free of computation (its user CPU time is ~0.2 s).
///
/// Load checks, in order, each failure naming the file and the rule: the file is readable; it is
/// at least a header long; the magic; the version; the header size, flags and body count; the
/// sizes against the file's size ("truncated: header promises N bytes, file has M"); the CRC
/// ("checksum mismatch: stored 0x.., computed 0x.."); then the structure: every count checked
/// against the bytes left before anything is allocated (so memory is bounded by the file size,
/// itself bounded by kMaxBakedPayloadBytes), every mesh by ValidateTriangleMesh (finite vertices,
/// indices in range, positive area), every normal finite and unit within kBakedNormalTolerance,
/// the BVH by TriangleBvh::Restore (tree shape, leaf ranges, depth, permutation, conservative
/// boxes), the sphere containing every vertex, and the metadata agreeing with the bodies (triangle
/// and vertex totals, closedness). The CRC catches accidental damage; the structural checks make a
/// file that passes it (a bug, or a hand-made file) unable to make a query read out of bounds.
/// What is not checked: that a body marked closed has no boundary edge (that needs the edge sort
/// the file exists to avoid) and that the normals match the geometry (a recomputed sliver normal
/// can differ by far more than round-off between builds); the bake established both.
///
/// Rejected alternatives: storing only vertices and triangles and rebuilding normals and the tree
/// at load (a file about half the size, similar load time on the VM above, but results that may
/// differ between builds, and an O(T log T) sort per load); a text or JSON format (several times
/// larger, and parsing doubles through text is slow and locale-prone); memory-mapping the arrays
/// in place (no validation before use; alignment and endianness tied to the machine).

#include <cstdint>
#include <string>
#include <vector>

#include "pliant/core/mesh_bake.h"
#include "pliant/core/rod_collision.h"
#include "pliant/core/status.h"

namespace pliant::core {

/// File magic, the first 8 bytes of every baked mesh file.
inline constexpr char kBakedMeshMagic[8] = {'P', 'L', 'I', 'A', 'N', 'T', 'B', 'K'};
/// The format version this build writes and the only one it reads.
inline constexpr std::uint32_t kBakedMeshFormatVersion = 1;
/// Size of the header (bytes).
inline constexpr std::uint32_t kBakedMeshHeaderBytes = 40;
/// Most bodies in one file.
inline constexpr std::uint32_t kMaxBakedBodies = 100000;
/// Most triangles in one body (2^24: far above what a 1 kHz query budget uses).
inline constexpr std::int32_t kMaxBakedTriangles = 1 << 24;
/// Most payload bytes (4 GiB): a load never allocates more than the file holds, and never this.
inline constexpr std::uint64_t kMaxBakedPayloadBytes = std::uint64_t{1} << 32;
/// Longest metadata string (bytes).
inline constexpr std::uint32_t kMaxBakedStringBytes = 1 << 16;
/// | |n| - 1 | allowed for a stored unit normal: normalized() leaves a few ulps (~1e-16); a
/// thousand times the round-off of any reasonable recomputation still passes, a damaged value
/// does not.
inline constexpr double kBakedNormalTolerance = 1e-9;

/// What `pliant bake` did to make the bodies: the summary `--verify` prints. Totals are over all
/// bodies.
struct BakedMeshInfo {
  /// Name of the mesh file the bodies came from (without its directory).
  std::string source_file;
  /// Its format as mesh import names it ("stl-binary", "obj", "glb", ...).
  std::string source_format;
  /// Metres per file unit used at import (m), finite and > 0.
  double unit_scale_m = 1.0;
  /// True when the file's triangles were split into one body per connected component.
  bool bodies_split = false;
  /// Triangles read from the file and kept by import (before the bake's repairs), >= 0.
  int input_triangles = 0;
  /// Triangles over all bodies; must equal the bodies' sum.
  int triangles = 0;
  /// Vertices over all bodies; must equal the bodies' sum.
  int vertices = 0;
  /// Connected components over all bodies, >= the number of bodies.
  int components = 0;
  /// True when every body is closed; must agree with the bodies' flags.
  bool closed = false;
  /// Boundary edges over all bodies, >= 0 (0 when closed).
  int boundary_edges = 0;
  /// Holes (boundary cycles) found by the bake, >= 0.
  int holes_found = 0;
  /// Of them, filled, in [0, holes_found].
  int holes_filled = 0;
  /// Intersecting face pairs left (reported, not repaired), >= 0.
  int self_intersections = 0;
  /// Largest symmetric Hausdorff distance added by simplification over the bodies (m), >= 0.
  double hausdorff_error_m = 0.0;
  /// Every repair of import and bake, in order (count >= 0; strings <= kMaxBakedStringBytes).
  std::vector<BakeRepair> repairs;
};

/// The contents of a baked mesh file.
struct BakedMesh {
  /// The bodies (>= 1, at most kMaxBakedBodies), each with normals, BVH and sphere.
  std::vector<CollisionBody> bodies;
  /// The bake summary.
  BakedMeshInfo info;
};

/// Facts about a baked file as written or read.
struct BakedFileStats {
  std::uint32_t format_version = 0;  ///< the header's version.
  std::uint64_t bytes = 0;           ///< file size (bytes), header included.
  std::uint32_t checksum = 0;        ///< CRC-32 of the payload.
};

/// Checks `mesh` against every rule LoadBakedMesh applies to a file's contents (see the design
/// note): body count, each mesh valid with unit normals, each BVH restorable from its arrays, each
/// sphere containing its vertices, the metadata in range and agreeing with the bodies, strings not
/// too long. The error names the body and the rule. Allocates (copies of the BVH arrays).
Status ValidateBakedMesh(const BakedMesh& mesh);

/// Writes `mesh` to `path`: validates it (ValidateBakedMesh), writes a new temporary file in the
/// same directory and renames it over `path`, so `path` is either the complete new file or left as
/// it was. `stats` (may be null) receives the size and checksum written. Fails, naming the file and
/// the reason, when validation, writing or the rename fails (the temporary file is removed). Never
/// throws.
Status SaveBakedMesh(const BakedMesh& mesh, const std::string& path,
                     BakedFileStats* stats = nullptr);

/// Adds one body's bake report to a file's summary, as `pliant bake` writes it: the counts summed,
/// `closed` and-ed, the Hausdorff error the largest, the repairs appended with `detail_prefix`
/// (e.g. "body 2: " in a file of several bodies, else empty) before each detail.
/// input_triangles and the import fields are the caller's.
void AddBodyToSummary(const BakeReport& report, const std::string& detail_prefix,
                      BakedMeshInfo* info);

/// Reads the baked mesh file at `path` into `out` (replaced only on success). Validates in the
/// order of the design note; the error starts with the path and names the rule ("<path>: not a
/// Pliant baked mesh (bad magic)", "<path>: format version 7 is not supported (this build reads
/// 1)", "<path>: truncated: header promises N bytes, file has M", "<path>: checksum mismatch:
/// stored 0x.., computed 0x..", "<path>: body 0: ..."). Never crashes, never throws, and allocates
/// at most about twice the file size on any input (the arrays, and transient buffers for the nodes
/// and boxes). `stats` (may be null) receives the header's
/// version, the file size and the checksum when the header and checksum are valid.
Status LoadBakedMesh(const std::string& path, BakedMesh* out, BakedFileStats* stats = nullptr);

/// A summary field of a baked file that disagrees with what its stored bodies give
/// (CheckBakedMeshSummary).
struct BakedSummaryMismatch {
  /// The field as the file and `--verify --json` name it ("components", "input_triangles", ...;
  /// "closed (body 2)" for a body's flag).
  std::string field;
  /// Its stored value, as text ("5588"); empty for a body that is not a manifold, consistently
  /// oriented surface (field "body N"), which has no summary field of its own.
  std::string stored;
  /// What the bodies give: a value ("1"), or a bound for a field that describes the mesh before
  /// the bake (">= 5588").
  std::string recomputed;
  /// How the recomputed value follows from the bodies, one phrase.
  std::string rule;
};

/// What CheckBakedMeshSummary compared.
struct BakedSummaryCheck {
  /// Every disagreement, in the file's field order; empty when the summary agrees.
  std::vector<BakedSummaryMismatch> mismatches;
  /// Fields recomputed from the bodies and compared exactly.
  std::vector<std::string> recomputed;
  /// Fields checked against a bound (they describe the mesh before the bake's repairs).
  std::vector<std::string> bounded;
  /// Fields not checked, each with the reason ("unit_scale_m: a choice at import").
  std::vector<std::string> not_checked;
};

/// Recomputes from the stored bodies what `pliant bake` reported in the summary and compares
/// (`pliant bake --verify`). LoadBakedMesh has already checked the totals (triangles, vertices,
/// closed); this adds what needs the edges of every body (an O(T log T) sort) and, for a bake
/// that did not simplify, CGAL's self-intersection count (about a second for 10^5 triangles), so
/// it is not part of a load. The rules, each one a bake cannot break (mesh_bake.h's stages):
///  - exact: components (edge-connected, summed over bodies); boundary_edges (edges of one face);
///    each body's closed flag (no boundary edge); holes_found - holes_filled = the boundary cycles
///    left (simplification keeps border edges and never joins two border vertices);
///    holes_filled = the sum of the "fill_holes" repair counts; self_intersections = CGAL's count
///    when no "simplify" repair (the bake counts before simplifying); hausdorff_error_m = 0 when
///    no "simplify" repair;
///  - bounds: input_triangles = triangles + faces removed by the counted repairs
///    ("remove_collapsed_faces", "remove_duplicate_faces", "remove_degenerate_faces",
///    "simplify") + debris triangles when no hole was filled (exact without "remove_debris"),
///    else >= the removed faces + one triangle per component; holes_found >= the holes the
///    hole repairs account for.
/// A body that is not a manifold, consistently oriented surface (no bake writes one) is itself a
/// mismatch, and its edge-derived fields are not recounted. `out` is replaced. Never throws.
void CheckBakedMeshSummary(const BakedMesh& mesh, BakedSummaryCheck* out);

}  // namespace pliant::core
