#include "pliant/curriculum/recording.h"

#include <cstring>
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

std::vector<std::uint8_t> EncodeChunk(const haptics::ServoSample* samples, int count) {
  if (count < 0 || samples == nullptr) count = 0;
  std::vector<std::uint8_t> blob;
  blob.reserve(kHeaderBytes + static_cast<std::size_t>(count) * kRecordBytesV1);
  WriteHeader(static_cast<std::uint32_t>(count), &blob);
  for (int i = 0; i < count; ++i) AppendRecord(samples[i], &blob);
  return blob;
}

core::Status DecodeChunk(const std::uint8_t* data, std::size_t size, const std::string& source,
                         std::vector<haptics::ServoSample>* out) {
  // Header: magic, record size, count; then exactly count records.
  if (data == nullptr || size < kHeaderBytes)
    return core::Status::Error(source + ": recording chunk of " + std::to_string(size) +
                               " bytes is shorter than its " + std::to_string(kHeaderBytes) +
                               "-byte header");
  if (std::memcmp(data, kMagic, sizeof(kMagic)) != 0)
    return core::Status::Error(source + ": recording chunk does not start with the magic \"PLR1\"");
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
