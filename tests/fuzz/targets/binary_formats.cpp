// Fuzz targets of the binary files a user may hand the program: a baked mesh (.pbk), a recording
// chunk as stored in the database, a database file, and a mesh through the import sandbox.

#include <zlib.h>

#include <filesystem>
#include <memory>
#include <cstring>
#include <string>
#include <vector>

#include "../fuzz_target.h"
#include "pliant/core/baked_mesh.h"
#include "pliant/core/mesh_import.h"
#include "pliant/core/triangle_mesh.h"
#include "pliant/curriculum/database.h"
#include "pliant/curriculum/recording.h"

namespace {

void RemoveScratch(const std::string& path) {
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) {
    std::filesystem::remove(path + suffix, ec);
  }
}

}  // namespace

// A loaded baked file always validates (LoadBakedMesh promises it) and its summary can be
// checked against its bodies; a refusal names the path.
//
// The file's CRC-32 would stop nearly every mutation at the checksum, so for inputs whose last byte
// is odd the target first makes the header agree with the bytes (payload size at offset 24, CRC
// at offset 32, of the 40-byte header): half the runs reach the body parser, half the checksum.
PLIANT_FUZZ_TARGET(baked_mesh) {
  static const std::string path = pliant::fuzz::ScratchPath("baked_mesh", ".pbk");
  constexpr std::size_t kHeader = pliant::core::kBakedMeshHeaderBytes;
  if (size > kHeader && (data[size - 1] & 1) != 0) {
    std::vector<std::uint8_t> fixed(data, data + size);
    const std::uint64_t payload = size - kHeader;
    for (int k = 0; k < 8; ++k) fixed[24 + k] = static_cast<std::uint8_t>(payload >> (8 * k));
    const std::uint32_t crc = static_cast<std::uint32_t>(
        crc32(crc32(0L, Z_NULL, 0), fixed.data() + kHeader, static_cast<uInt>(payload)));
    for (int k = 0; k < 4; ++k) fixed[32 + k] = static_cast<std::uint8_t>(crc >> (8 * k));
    pliant::fuzz::WriteScratch(path, fixed.data(), fixed.size());
  } else {
    pliant::fuzz::WriteScratch(path, data, size);
  }
  pliant::core::BakedMesh mesh;
  const pliant::core::Status s = pliant::core::LoadBakedMesh(path, &mesh);
  if (!s.ok()) {
    PLIANT_FUZZ_CHECK(s.message().rfind(path, 0) == 0, s.message());
  } else {
    const pliant::core::Status valid = pliant::core::ValidateBakedMesh(mesh);
    PLIANT_FUZZ_CHECK(valid.ok(), valid.message());
    pliant::fuzz::NoteAccepted();
    // What `bake --verify` does next: the summary against the stored bodies (item 12).
    pliant::core::BakedSummaryCheck check;
    pliant::core::CheckBakedMeshSummary(mesh, &check);
    // Each disagreement names its field and what the bodies give (a body that is not a manifold
    // surface has no stored value to quote: `stored` is empty then).
    for (const pliant::core::BakedSummaryMismatch& m : check.mismatches) {
      PLIANT_FUZZ_CHECK(!m.field.empty() && !m.recomputed.empty() && !m.rule.empty(), m.field);
    }
  }
  RemoveScratch(path);
  return 0;
}

// A decoded chunk is in canonical form after one round: it encodes back to the input's size, and
// that encoding decodes and encodes to itself bit for bit (the input itself may differ only where a
// 32-bit field held a signalling NaN, which comes back quiet; a full_update byte other than 0 or 1
// is refused, which fuzzing found accepted).
PLIANT_FUZZ_TARGET(recording_chunk) {
  std::vector<pliant::haptics::ServoSample> samples;
  const pliant::core::Status s =
      pliant::curriculum::DecodeChunk(data, size, "fuzz chunk", &samples);
  if (!s.ok()) {
    PLIANT_FUZZ_CHECK(s.message().find("fuzz chunk") != std::string::npos, s.message());
    PLIANT_FUZZ_CHECK(samples.empty(), s.message());
    return 0;
  }
  pliant::fuzz::NoteAccepted();
  PLIANT_FUZZ_CHECK(!samples.empty(), "an accepted chunk holds records");
  if (size >= 4 && std::memcmp(data, "PLR2", 4) == 0) {
    // A compact chunk: its samples survive a compact round (the encoder may choose other
    // predictors than the input did, so the bytes may differ, the v1 records may not).
    const std::vector<std::uint8_t> v1 =
        pliant::curriculum::EncodeChunk(samples.data(), static_cast<int>(samples.size()));
    const std::vector<std::uint8_t> compact =
        pliant::curriculum::EncodeChunkCompact(samples.data(), static_cast<int>(samples.size()));
    std::vector<pliant::haptics::ServoSample> back;
    const pliant::core::Status sc = pliant::curriculum::DecodeChunk(compact.data(), compact.size(), "fuzz chunk", &back);
    PLIANT_FUZZ_CHECK(sc.ok(), sc.message());
    PLIANT_FUZZ_CHECK(pliant::curriculum::EncodeChunk(back.data(), static_cast<int>(back.size())) == v1,
                      "a compact round changed the records");
    return 0;
  }
  const std::vector<std::uint8_t> once =
      pliant::curriculum::EncodeChunk(samples.data(), static_cast<int>(samples.size()));
  PLIANT_FUZZ_CHECK(once.size() == size, "re-encoded " + std::to_string(once.size()) + " bytes of " +
                                             std::to_string(size));
  std::vector<pliant::haptics::ServoSample> again;
  const pliant::core::Status s2 =
      pliant::curriculum::DecodeChunk(once.data(), once.size(), "fuzz chunk", &again);
  PLIANT_FUZZ_CHECK(s2.ok(), s2.message());
  const std::vector<std::uint8_t> twice =
      pliant::curriculum::EncodeChunk(again.data(), static_cast<int>(again.size()));
  PLIANT_FUZZ_CHECK(twice == once, "the second round changed the encoding");
  return 0;
}

// Any file as a database: opened or refused naming the path; once open, every listing, session,
// event list and recording reads or fails with a message, never a crash.
PLIANT_FUZZ_TARGET(database) {
  static const std::string path = pliant::fuzz::ScratchPath("database", ".db");
  RemoveScratch(path);
  pliant::fuzz::WriteScratch(path, data, size);
  {
    std::unique_ptr<pliant::curriculum::Database> db;
    const pliant::core::Status s = pliant::curriculum::Database::Open(path, false, &db);
    if (!s.ok()) {
      PLIANT_FUZZ_CHECK(s.message().find(path) != std::string::npos, s.message());
    } else {
      pliant::fuzz::NoteAccepted();
      std::string integrity;
      (void)db->IntegrityCheck(&integrity);
      std::vector<pliant::curriculum::TraineeRow> trainees;
      (void)db->ListTrainees(&trainees);
      std::vector<pliant::curriculum::SessionRow> sessions;
      if (db->ListSessions(pliant::curriculum::SessionFilter{}, &sessions).ok()) {
        int shown = 0;
        for (const pliant::curriculum::SessionRow& row : sessions) {
          if (++shown > 16) break;
          pliant::curriculum::SessionRow one;
          const pliant::core::Status g = db->GetSession(row.id, &one);
          PLIANT_FUZZ_CHECK(g.ok() || !g.message().empty(), "GetSession");
          std::vector<pliant::curriculum::EventRow> events;
          (void)db->ListEvents(row.id, &events);
          std::vector<pliant::haptics::ServoSample> recording;
          const pliant::core::Status r = db->ReadRecording(row.id, &recording);
          PLIANT_FUZZ_CHECK(r.ok() || !r.message().empty(), "ReadRecording");
        }
      }
    }
  }
  RemoveScratch(path);
  return 0;
}

// A mesh file of any format through ImportMesh and its sandbox (the child process and limits):
// the format is taken from the content as a user's file name would give it. Crashes and hangs of
// assimp are the sandbox's to catch; what is fuzzed is the screen, the sandbox and the parent's
// check of the child's answer.
PLIANT_FUZZ_TARGET(mesh_import) {
  const std::string head(reinterpret_cast<const char*>(data), size < 16 ? size : 16);
  std::string ext = ".stl";
  if (head.rfind("ply", 0) == 0) {
    ext = ".ply";
  } else if (head.rfind("glTF", 0) == 0) {
    ext = ".glb";
  } else if (head.find('{') != std::string::npos) {
    ext = ".gltf";
  } else if (head.rfind("v ", 0) == 0 || head.rfind("#", 0) == 0 || head.rfind("o ", 0) == 0 ||
             head.rfind("mtllib", 0) == 0) {
    ext = ".obj";
  }
  const std::string path = pliant::fuzz::ScratchPath("mesh_import", ext);
  pliant::fuzz::WriteScratch(path, data, size);
  pliant::core::MeshImportOptions options;
  options.unit_scale_m = 1e-3;
  options.bodies = pliant::core::MeshImportOptions::Bodies::kSplitConnected;
  options.sandbox.wall_limit_s = 10.0;
  options.sandbox.cpu_limit_s = 10.0;
  options.sandbox.memory_limit_bytes = std::int64_t{512} << 20;
  std::vector<pliant::core::TriangleMesh> meshes;
  pliant::core::MeshImportReport report;
  const pliant::core::Status s = pliant::core::ImportMesh(path, options, &meshes, &report);
  if (!s.ok()) {
    PLIANT_FUZZ_CHECK(s.message().rfind(path, 0) == 0, s.message());
    PLIANT_FUZZ_CHECK(meshes.empty(), s.message());
  } else {
    int triangles = 0;
    for (const pliant::core::TriangleMesh& m : meshes) {
      const pliant::core::Status valid = pliant::core::ValidateTriangleMesh(m);
      PLIANT_FUZZ_CHECK(valid.ok(), valid.message());
      triangles += m.num_triangles();
    }
    pliant::fuzz::NoteAccepted();
    PLIANT_FUZZ_CHECK(triangles == report.triangles && report.bodies == static_cast<int>(meshes.size()),
                      "report counts");
  }
  RemoveScratch(path);
  return 0;
}
