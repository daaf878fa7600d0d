#include "pliant/curriculum/recording.h"

#include <zstd.h>

#include <cstring>
#include <iterator>
#include <limits>

namespace pliant::curriculum {
namespace {

// Chunk header: the magic bytes "PLR1" in file order (the u32 0x31524C50 read little-endian),
// record bytes, record count.
constexpr std::uint8_t kMagic[4] = {'P', 'L', 'R', '1'};
constexpr std::size_t kHeaderBytes = 12;
// One SampleContact: i32 object, i32 triangle, f32 force, f32 penetration, f32 arc, f32 point[3].
constexpr int kContactBytes = 4 + 4 + 4 + 4 + 4 + 12;
// The record layout of recording.h, field by field.
constexpr int kRecordBytesV1 = 8 + 8 + 24 + 72 + 24 + 24 + 12 + 24 + 12 + 4 + 2 + 1 + 1 + 4 + 4 + 4 +
                               4 + 8 + 8 + haptics::kMaxSampleContacts * kContactBytes;

// Little-endian byte writer: every value goes out byte by byte (shifts of its bit pattern), so the
// layout is the documented one whatever the host's byte order.
class ByteWriter {
 public:
  explicit ByteWriter(std::vector<std::uint8_t>* out) : out_(out) {}
  void U8(std::uint8_t v) { out_->push_back(v); }
  void U16(std::uint16_t v) { Unsigned(v, 2); }
  void U32(std::uint32_t v) { Unsigned(v, 4); }
  void U64(std::uint64_t v) { Unsigned(v, 8); }
  void I32(std::int32_t v) { U32(static_cast<std::uint32_t>(v)); }
  void I64(std::int64_t v) { U64(static_cast<std::uint64_t>(v)); }
  void F32(float v) {
    std::uint32_t bits;
    std::memcpy(&bits, &v, sizeof(bits));
    U32(bits);
  }
  void F64(double v) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof(bits));
    U64(bits);
  }

 private:
  void Unsigned(std::uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) out_->push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  std::vector<std::uint8_t>* out_;
};

// Little-endian byte reader over a range the caller has checked to be long enough.
class ByteReader {
 public:
  explicit ByteReader(const std::uint8_t* p) : p_(p) {}
  std::uint8_t U8() { return *p_++; }
  std::uint16_t U16() { return static_cast<std::uint16_t>(Unsigned(2)); }
  std::uint32_t U32() { return static_cast<std::uint32_t>(Unsigned(4)); }
  std::uint64_t U64() { return Unsigned(8); }
  std::int32_t I32() { return static_cast<std::int32_t>(U32()); }
  std::int64_t I64() { return static_cast<std::int64_t>(U64()); }
  float F32() {
    const std::uint32_t bits = U32();
    float v;
    std::memcpy(&v, &bits, sizeof(v));
    return v;
  }
  double F64() {
    const std::uint64_t bits = U64();
    double v;
    std::memcpy(&v, &bits, sizeof(v));
    return v;
  }

 private:
  std::uint64_t Unsigned(int bytes) {
    std::uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) v |= static_cast<std::uint64_t>(p_[i]) << (8 * i);
    p_ += bytes;
    return v;
  }
  const std::uint8_t* p_;
};

void WriteHeader(std::uint32_t count, std::vector<std::uint8_t>* blob) {
  ByteWriter w(blob);
  for (std::uint8_t b : kMagic) w.U8(b);
  w.U32(static_cast<std::uint32_t>(kRecordBytesV1));
  w.U32(count);
}


// Decodes one record; false when its full_update byte is neither 0 nor 1 (a corrupt record:
// the encoder writes only those, so a decoded chunk encodes back to the same bytes).
bool ReadRecord(const std::uint8_t* p, haptics::ServoSample* s, int* bad_flag) {
  ByteReader r(p);
  s->tick = r.I64();
  s->time_s = r.F64();
  for (int i = 0; i < 3; ++i) s->pose.position_m[i] = r.F64();
  for (int row = 0; row < 3; ++row)
    for (int col = 0; col < 3; ++col) s->pose.rotation(row, col) = r.F64();
  for (int i = 0; i < 3; ++i) s->client_force_n[i] = r.F64();
  for (int i = 0; i < 3; ++i) s->force_n[i] = r.F64();
  for (int i = 0; i < 3; ++i) s->torque_nm[i] = r.F32();
  for (int i = 0; i < 3; ++i) s->tip_position_m[i] = r.F64();
  for (int i = 0; i < 3; ++i) s->velocity_m_per_s[i] = r.F32();
  s->buttons = r.U32();
  s->contacts = r.U16();
  const std::uint8_t full_update = r.U8();
  if (full_update > 1) {
    *bad_flag = full_update;
    return false;
  }
  s->full_update = full_update != 0;
  s->budget_level = r.U8();
  s->max_penetration_m = r.F32();
  s->force_scale = r.F32();
  s->safety_events = r.U32();
  s->device_error = r.U32();
  s->tick_cost_ns = r.I64();
  s->period_ns = r.I64();
  for (haptics::SampleContact& c : s->contact) {
    c.object = r.I32();
    c.triangle = r.I32();
    c.normal_force_n = r.F32();
    c.penetration_m = r.F32();
    c.arc_length_m = r.F32();
    for (int i = 0; i < 3; ++i) c.point_m[i] = r.F32();
  }
  return true;
}

}  // namespace

int RecordBytes() { return kRecordBytesV1; }

void AppendRecord(const haptics::ServoSample& s, std::vector<std::uint8_t>* blob) {
  ByteWriter w(blob);
  w.I64(s.tick);
  w.F64(s.time_s);
  for (int i = 0; i < 3; ++i) w.F64(s.pose.position_m[i]);
  for (int row = 0; row < 3; ++row)
    for (int col = 0; col < 3; ++col) w.F64(s.pose.rotation(row, col));
  for (int i = 0; i < 3; ++i) w.F64(s.client_force_n[i]);
  for (int i = 0; i < 3; ++i) w.F64(s.force_n[i]);
  for (int i = 0; i < 3; ++i) w.F32(static_cast<float>(s.torque_nm[i]));
  for (int i = 0; i < 3; ++i) w.F64(s.tip_position_m[i]);
  for (int i = 0; i < 3; ++i) w.F32(static_cast<float>(s.velocity_m_per_s[i]));
  w.U32(s.buttons);
  // Contact counts beyond u16 do not occur (a rod has a few dozen capsules); clamp, never wrap.
  const int contacts = s.contacts < 0 ? 0 : (s.contacts > 0xFFFF ? 0xFFFF : s.contacts);
  w.U16(static_cast<std::uint16_t>(contacts));
  w.U8(s.full_update ? 1 : 0);
  w.U8(s.budget_level);
  w.F32(static_cast<float>(s.max_penetration_m));
  w.F32(static_cast<float>(s.force_scale));
  w.U32(s.safety_events);
  w.U32(s.device_error);
  w.I64(s.tick_cost_ns);
  w.I64(s.period_ns);
  for (const haptics::SampleContact& c : s.contact) {
    w.I32(c.object);
    w.I32(c.triangle);
    w.F32(c.normal_force_n);
    w.F32(c.penetration_m);
    w.F32(c.arc_length_m);
    for (int i = 0; i < 3; ++i) w.F32(c.point_m[i]);
  }
}

namespace {

constexpr std::uint8_t kMagicV2[4] = {'P', 'L', 'R', '2'};
constexpr std::size_t kHeaderBytesV2 = 16;  // magic, record bytes, count, raw bytes
constexpr int kZstdLevel = 3;

// The v1 record's fields, their widths in bytes in layout order (recording.h, AppendRecord).
constexpr int kTickFieldWidths[] = {8, 8,                          // tick, time
                                    8, 8, 8,                       // position
                                    8, 8, 8, 8, 8, 8, 8, 8, 8,     // rotation
                                    8, 8, 8, 8, 8, 8,              // client force, force
                                    4, 4, 4,                       // torque
                                    8, 8, 8,                       // tip
                                    4, 4, 4,                       // velocity
                                    4, 2, 1, 1, 4, 4, 4, 4, 8, 8};  // buttons .. period
constexpr int kContactFieldWidths[] = {4, 4, 4, 4, 4, 4, 4, 4};   // object .. point[3]
constexpr int kFieldCount = static_cast<int>(std::size(kTickFieldWidths)) +
                            haptics::kMaxSampleContacts * static_cast<int>(std::size(kContactFieldWidths));
constexpr int SumOf(const int* w, std::size_t n) { return n == 0 ? 0 : w[0] + SumOf(w + 1, n - 1); }
static_assert(SumOf(kTickFieldWidths, std::size(kTickFieldWidths)) +
                      haptics::kMaxSampleContacts * SumOf(kContactFieldWidths, std::size(kContactFieldWidths)) ==
                  kRecordBytesV1,
              "the compact codec's field table must match the v1 record layout");
static_assert(SumOf(kContactFieldWidths, std::size(kContactFieldWidths)) == kContactBytes);

// Width of field f (0 .. kFieldCount - 1).
int FieldWidth(int f) {
  constexpr int kTick = static_cast<int>(std::size(kTickFieldWidths));
  return f < kTick ? kTickFieldWidths[f] : kContactFieldWidths[(f - kTick) % static_cast<int>(std::size(kContactFieldWidths))];
}

std::uint64_t ReadLe(const std::uint8_t* p, int w) {
  std::uint64_t v = 0;
  for (int k = 0; k < w; ++k) v |= static_cast<std::uint64_t>(p[k]) << (8 * k);
  return v;
}

void WriteLe(std::uint64_t v, int w, std::uint8_t* p) {
  for (int k = 0; k < w; ++k) p[k] = static_cast<std::uint8_t>(v >> (8 * k));
}

std::uint64_t Mask(int w) { return w >= 8 ? ~0ull : (1ull << (8 * w)) - 1; }

// Zigzag of a w-byte two's-complement residual: small magnitudes, either sign, to small codes.
std::uint64_t Zig(std::uint64_t r, int w) {
  const int bits = 8 * w;
  const std::uint64_t m = Mask(w);
  r &= m;
  const bool negative = ((r >> (bits - 1)) & 1u) != 0;
  return ((r << 1) ^ (negative ? m : 0)) & m;
}

std::uint64_t Unzig(std::uint64_t z, int w) {
  const std::uint64_t m = Mask(w);
  return ((z >> 1) ^ ((z & 1u) != 0 ? m : 0)) & m;
}

// The prediction of value i from the previous two of the field, by order 0 (none), 1 (the last)
// or 2 (the linear extrapolation of the last two), in w-byte wrapping arithmetic.
std::uint64_t Predict(int order, const std::uint64_t* u, int i, int w) {
  if (order == 0 || i == 0) return 0;
  if (order == 1 || i == 1) return u[i - 1];
  return (2 * u[i - 1] - u[i - 2]) & Mask(w);
}

int SignificantBytes(std::uint64_t z) {
  int n = 0;
  while (z != 0) ++n, z >>= 8;
  return n;
}

// The v2 transform (recording.h): per field the predictor order (0, 1, 2) that leaves the fewest
// significant residual bytes over the chunk; its zigzagged residuals written byte plane by byte
// plane (byte j of field f for every record, then byte j + 1, ...). `out` gets one order byte per
// field, then count x kRecordBytesV1 plane bytes.
void PredictShuffle(const std::uint8_t* records, int count, std::vector<std::uint8_t>* out) {
  const std::size_t r = kRecordBytesV1;
  out->assign(kFieldCount + static_cast<std::size_t>(count) * r, 0);
  std::vector<std::uint64_t> u(static_cast<std::size_t>(count));
  std::size_t offset = 0;
  for (int f = 0; f < kFieldCount; ++f) {
    const int w = FieldWidth(f);
    for (int i = 0; i < count; ++i) u[static_cast<std::size_t>(i)] = ReadLe(records + static_cast<std::size_t>(i) * r + offset, w);
    int best = 0;
    long best_cost = -1;
    for (int order = 0; order <= 2; ++order) {
      long cost = 0;
      for (int i = 0; i < count; ++i) cost += SignificantBytes(Zig(u[static_cast<std::size_t>(i)] - Predict(order, u.data(), i, w), w));
      if (best_cost < 0 || cost < best_cost) best_cost = cost, best = order;
    }
    (*out)[static_cast<std::size_t>(f)] = static_cast<std::uint8_t>(best);
    std::uint8_t* planes = out->data() + kFieldCount;
    for (int i = 0; i < count; ++i) {
      const std::uint64_t z = Zig(u[static_cast<std::size_t>(i)] - Predict(best, u.data(), i, w), w);
      for (int j = 0; j < w; ++j)
        planes[(offset + static_cast<std::size_t>(j)) * static_cast<std::size_t>(count) + static_cast<std::size_t>(i)] =
            static_cast<std::uint8_t>(z >> (8 * j));
    }
    offset += static_cast<std::size_t>(w);
  }
}

// The inverse of PredictShuffle; false on an order byte other than 0, 1, 2.
bool UnpredictShuffle(const std::uint8_t* in, int count, std::uint8_t* records) {
  const std::size_t r = kRecordBytesV1;
  const std::uint8_t* planes = in + kFieldCount;
  std::vector<std::uint64_t> u(static_cast<std::size_t>(count));
  std::size_t offset = 0;
  for (int f = 0; f < kFieldCount; ++f) {
    const int w = FieldWidth(f);
    const int order = in[f];
    if (order > 2) return false;
    for (int i = 0; i < count; ++i) {
      std::uint64_t z = 0;
      for (int j = 0; j < w; ++j)
        z |= static_cast<std::uint64_t>(
                 planes[(offset + static_cast<std::size_t>(j)) * static_cast<std::size_t>(count) + static_cast<std::size_t>(i)])
             << (8 * j);
      u[static_cast<std::size_t>(i)] = (Unzig(z, w) + Predict(order, u.data(), i, w)) & Mask(w);
      WriteLe(u[static_cast<std::size_t>(i)], w, records + static_cast<std::size_t>(i) * r + offset);
    }
    offset += static_cast<std::size_t>(w);
  }
  return true;
}

}  // namespace

std::vector<std::uint8_t> EncodeChunkCompact(const haptics::ServoSample* samples, int count) {
  if (count < 0 || samples == nullptr) count = 0;
  std::vector<std::uint8_t> records;
  records.reserve(static_cast<std::size_t>(count) * kRecordBytesV1);
  for (int i = 0; i < count; ++i) AppendRecord(samples[i], &records);
  std::vector<std::uint8_t> planes;
  PredictShuffle(records.data(), count, &planes);
  std::vector<std::uint8_t> blob;
  blob.reserve(kHeaderBytesV2 + ZSTD_compressBound(planes.size()));
  ByteWriter w(&blob);
  for (std::uint8_t b : kMagicV2) w.U8(b);
  w.U32(static_cast<std::uint32_t>(kRecordBytesV1));
  w.U32(static_cast<std::uint32_t>(count));
  w.U32(static_cast<std::uint32_t>(planes.size()));
  blob.resize(kHeaderBytesV2 + ZSTD_compressBound(planes.size()));
  // Level 3 with the frame's content checksum (4 bytes a chunk): a corrupted chunk is refused
  // rather than read back as other numbers.
  ZSTD_CCtx* cctx = ZSTD_createCCtx();
  std::size_t n = static_cast<std::size_t>(-1);
  if (cctx != nullptr) {
    ZSTD_CCtx_setParameter(cctx, ZSTD_c_compressionLevel, kZstdLevel);
    ZSTD_CCtx_setParameter(cctx, ZSTD_c_checksumFlag, 1);
    n = ZSTD_compress2(cctx, blob.data() + kHeaderBytesV2, blob.size() - kHeaderBytesV2, planes.data(), planes.size());
    ZSTD_freeCCtx(cctx);
  }
  // The bound holds by construction; a failure (memory) leaves an empty frame, which the decoder
  // refuses, so a recording never holds a chunk that reads back wrong.
  blob.resize(kHeaderBytesV2 + (cctx == nullptr || ZSTD_isError(n) ? 0 : n));
  return blob;
}

std::vector<std::uint8_t> EncodeChunk(const haptics::ServoSample* samples, int count) {
  if (count < 0 || samples == nullptr) count = 0;
  std::vector<std::uint8_t> blob;
  blob.reserve(kHeaderBytes + static_cast<std::size_t>(count) * kRecordBytesV1);
  WriteHeader(static_cast<std::uint32_t>(count), &blob);
  for (int i = 0; i < count; ++i) AppendRecord(samples[i], &blob);
  return blob;
}

namespace {

// A v2 chunk: the header's sizes checked against each other and the frame's own before a byte is
// allocated, then the frame decompressed into exactly that many bytes and read back as v1.
core::Status DecodeCompact(const std::uint8_t* data, std::size_t size, const std::string& source,
                           std::vector<haptics::ServoSample>* out) {
  if (size < kHeaderBytesV2)
    return core::Status::Error(source + ": compact recording chunk of " + std::to_string(size) +
                               " bytes is shorter than its 16-byte header");
  ByteReader r(data + 4);
  const std::uint32_t record_bytes = r.U32();
  const std::uint32_t count = r.U32();
  const std::uint32_t raw = r.U32();
  if (record_bytes != static_cast<std::uint32_t>(kRecordBytesV1))
    return core::Status::Error(source + ": compact recording chunk records are " + std::to_string(record_bytes) +
                               " bytes, this build reads " + std::to_string(kRecordBytesV1) + "-byte records (layout v1)");
  if (count < 1 || count > static_cast<std::uint32_t>(kMaxChunkTicks) * 100u)
    return core::Status::Error(source + ": compact recording chunk holds " + std::to_string(count) +
                               " records by its header (must be 1.." + std::to_string(kMaxChunkTicks * 100) + ")");
  const std::uint64_t fields = kFieldCount;
  if (fields + static_cast<std::uint64_t>(count) * record_bytes != raw)
    return core::Status::Error(source + ": compact recording chunk says " + std::to_string(raw) + " raw bytes for " +
                               std::to_string(count) + " records of " + std::to_string(record_bytes) + " bytes and " +
                               std::to_string(fields) + " field orders");
  const unsigned long long content = ZSTD_getFrameContentSize(data + kHeaderBytesV2, size - kHeaderBytesV2);
  if (content != raw)
    return core::Status::Error(source + ": compact recording chunk's zstd frame is not one frame of " +
                               std::to_string(raw) + " bytes");
  std::vector<std::uint8_t> planes(raw);
  const std::size_t got = ZSTD_decompress(planes.data(), planes.size(), data + kHeaderBytesV2, size - kHeaderBytesV2);
  if (ZSTD_isError(got) || got != raw)
    return core::Status::Error(source + ": compact recording chunk does not decompress (" +
                               std::string(ZSTD_isError(got) ? ZSTD_getErrorName(got) : "short") + ")");
  std::vector<std::uint8_t> v1;
  v1.reserve(kHeaderBytes + static_cast<std::size_t>(count) * record_bytes);
  WriteHeader(count, &v1);
  v1.resize(kHeaderBytes + static_cast<std::size_t>(count) * record_bytes);
  if (!UnpredictShuffle(planes.data(), static_cast<int>(count), v1.data() + kHeaderBytes))
    return core::Status::Error(source + ": compact recording chunk has a predictor order other than 0, 1 or 2");
  return DecodeChunk(v1.data(), v1.size(), source, out);
}

}  // namespace

core::Status CheckChunkShape(const std::uint8_t* data, std::size_t size, int ticks, const std::string& source) {
  const bool compact = size >= kHeaderBytesV2 && std::memcmp(data, kMagicV2, sizeof(kMagicV2)) == 0;
  const bool plain = size >= kHeaderBytes && std::memcmp(data, kMagic, sizeof(kMagic)) == 0;
  if (!compact && !plain)
    return core::Status::Error(source + ": blob of " + std::to_string(size) + " bytes is not a recording chunk (no \"PLR1\" or \"PLR2\" header)");
  ByteReader r(data + 4);
  const std::uint32_t record_bytes = r.U32();
  const std::uint32_t count = r.U32();
  if (record_bytes != static_cast<std::uint32_t>(kRecordBytesV1) || count != static_cast<std::uint32_t>(ticks))
    return core::Status::Error(source + ": chunk header says " + std::to_string(count) + " records of " +
                               std::to_string(record_bytes) + " bytes, not " + std::to_string(ticks) + " of " +
                               std::to_string(kRecordBytesV1));
  if (plain) {
    const std::uint64_t expected = kHeaderBytes + static_cast<std::uint64_t>(count) * record_bytes;
    if (size != expected)
      return core::Status::Error(source + ": blob of " + std::to_string(size) + " bytes is not a chunk of " +
                                 std::to_string(ticks) + " ticks (" + std::to_string(expected) + " bytes)");
    return core::Status::Ok();
  }
  const std::uint32_t raw = r.U32();
  const std::uint64_t want = kFieldCount + static_cast<std::uint64_t>(count) * record_bytes;
  if (raw != want || ZSTD_getFrameContentSize(data + kHeaderBytesV2, size - kHeaderBytesV2) != want)
    return core::Status::Error(source + ": compact chunk's sizes disagree (header " + std::to_string(raw) +
                               " raw bytes, " + std::to_string(want) + " expected for " + std::to_string(ticks) + " ticks)");
  return core::Status::Ok();
}

core::Status DecodeChunk(const std::uint8_t* data, std::size_t size, const std::string& source,
                         std::vector<haptics::ServoSample>* out) {
  // Header: magic, record size, count; then exactly count records.
  if (data == nullptr || size < kHeaderBytes)
    return core::Status::Error(source + ": recording chunk of " + std::to_string(size) +
                               " bytes is shorter than its " + std::to_string(kHeaderBytes) +
                               "-byte header");
  if (size >= 4 && std::memcmp(data, kMagicV2, sizeof(kMagicV2)) == 0) return DecodeCompact(data, size, source, out);
  if (std::memcmp(data, kMagic, sizeof(kMagic)) != 0)
    return core::Status::Error(source + ": recording chunk does not start with the magic \"PLR1\" or \"PLR2\"");
  ByteReader r(data + 4);
  const std::uint32_t record_bytes = r.U32();
  const std::uint32_t count = r.U32();
  if (record_bytes != static_cast<std::uint32_t>(kRecordBytesV1))
    return core::Status::Error(source + ": recording chunk records are " + std::to_string(record_bytes) +
                               " bytes, this build reads " + std::to_string(kRecordBytesV1) +
                               "-byte records (layout v1)");
  // count * record_bytes fits in 64 bits (both < 2^32), so the comparison cannot overflow.
  const std::uint64_t expected = kHeaderBytes + static_cast<std::uint64_t>(count) * record_bytes;
  if (expected != size)
    return core::Status::Error(source + ": recording chunk of " + std::to_string(size) + " bytes holds " +
                               std::to_string(count) + " records by its header, which needs " +
                               std::to_string(expected) + " bytes");
  if (count < 1) return core::Status::Error(source + ": recording chunk holds no records");
  // Decode.
  const std::size_t base = out->size();
  out->resize(base + count);
  for (std::uint32_t i = 0; i < count; ++i) {
    int bad_flag = 0;
    if (!ReadRecord(data + kHeaderBytes + static_cast<std::size_t>(i) * kRecordBytesV1, &(*out)[base + i],
                    &bad_flag)) {
      out->resize(base);
      return core::Status::Error(source + ": recording chunk record " + std::to_string(i) +
                                 ": full_update must be 0 or 1 (got " + std::to_string(bad_flag) + ")");
    }
  }
  return core::Status::Ok();
}

}  // namespace pliant::curriculum
