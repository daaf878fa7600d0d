#pragma once
/// \file recording.h
/// The on-disk form of a session's ticks: fixed-size little-endian records packed into chunks of at
/// most kMaxChunkTicks ticks (100 ms at 1 kHz), one SQLite blob per chunk (database.h). Poses and
/// forces are stored as IEEE doubles, bit for bit, so a replay from a recording can reproduce a
/// virtual-time run exactly; the rotation is stored as its 9 matrix entries (a quaternion round
/// trip would change the last bits).
///
/// Record layout v1 (kRecordBytes bytes, little-endian, no padding):
///   i64 tick | f64 time_s | f64 position_m[3] | f64 rotation[9] (row-major) |
///   f64 client_force_n[3] | f64 force_n[3] | f32 torque_nm[3] | f64 tip_position_m[3] |
///   f32 velocity_m_per_s[3] | u32 buttons | u16 contacts | u8 full_update | u8 budget_level |
///   f32 max_penetration_m | f32 force_scale | u32 safety_events | u32 device_error |
///   i64 tick_cost_ns | i64 period_ns |
///   kMaxSampleContacts x { i32 object | i32 triangle | f32 normal_force_n | f32 penetration_m |
///                          f32 arc_length_m | f32 point_m[3] }
/// A chunk blob is: u32 magic "PLR1" | u32 record_bytes | u32 count | count records.
///
/// Compact chunks (v2, what the recorder writes; issue 16, item 6): u32 magic "PLR2" |
/// u32 record_bytes | u32 count | u32 raw_bytes (= count x record_bytes) | one zstd frame (level
/// 3, its content size and checksum set) of the v1 records transformed: byte plane b of record i stored at
/// b x count + i, each byte XORed with the same byte of record i - 1. Successive ticks differ in
/// few bits (a pose moves micrometres, most contact slots stay empty, the tick counter steps by
/// one), so the planes are mostly zeros and runs, which zstd packs small. Lossless by
/// construction: the decoder undoes the XOR and the shuffle and reads the v1 records, so a replay
/// of a compact recording is bit for bit that of a v1 one. v1 chunks stay readable. Rejected: a
/// float-aware predictor (a second-order delta of the doubles, as FPC does), more code for a few
/// bytes a tick; zstd's dictionary mode, a dictionary to ship and version.

#include <cstdint>
#include <string>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/haptics/servo_client.h"

namespace pliant::curriculum {

/// Most ticks in one chunk (100 ms at 1 kHz; fewer at the end of a session or at higher rates).
constexpr int kMaxChunkTicks = 100;
/// Bytes of one record (layout above).
int RecordBytes();

/// Appends one sample's record to `blob` (the records of a chunk; EncodeChunk adds the header).
void AppendRecord(const haptics::ServoSample& sample, std::vector<std::uint8_t>* blob);
/// Encodes `count` samples as one chunk blob (header + records). Allocates.
std::vector<std::uint8_t> EncodeChunk(const haptics::ServoSample* samples, int count);
/// Encodes `count` samples as one compact (v2) chunk blob. Allocates.
std::vector<std::uint8_t> EncodeChunkCompact(const haptics::ServoSample* samples, int count);
/// Checks a chunk blob's shape without decoding it: a v1 or v2 header for `ticks` records of this
/// build's layout, a v1 blob of exactly that size, a v2 blob whose raw size and zstd frame content
/// size agree with it. What a writer checks before storing (Database::AppendChunk); the decoder
/// checks the rest (frame checksum, record contents) on read.
core::Status CheckChunkShape(const std::uint8_t* data, std::size_t size, int ticks, const std::string& source);
/// Decodes a chunk blob (v1 or compact v2), appending its samples to `out` (nothing appended on an
/// error). A v2 chunk's sizes are checked against each other and its zstd frame's before anything
/// is allocated, so a hostile blob cannot ask for more than 100 x kMaxChunkTicks records. Errors
/// (bad magic, record size, length, no records, a full_update byte other than 0 or
/// 1) name the rule; `source` names the chunk in messages ("session 12 chunk 7"). A
/// decoded chunk encodes back to the same bytes, except that a signalling NaN stored in a 32-bit
/// field comes back quiet.
core::Status DecodeChunk(const std::uint8_t* data, std::size_t size, const std::string& source,
                         std::vector<haptics::ServoSample>* out);

}  // namespace pliant::curriculum
