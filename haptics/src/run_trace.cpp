#include "pliant/haptics/run_trace.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cerrno>
#include <cstring>

namespace pliant::haptics {
namespace {

void HashDouble(double v, std::uint64_t* hash) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  for (int i = 0; i < 8; ++i) {
    *hash ^= (bits >> (8 * i)) & 0xffu;
    *hash *= 1099511628211ull;  // FNV-1a 64 prime
  }
}

void AppendDouble(double v, std::string* out) {
  char buffer[32];
  const auto r = std::to_chars(buffer, buffer + sizeof buffer, v);
  out->append(buffer, r.ptr);
}

void AppendInt(long long v, std::string* out) {
  char buffer[24];
  const auto r = std::to_chars(buffer, buffer + sizeof buffer, v);
  out->append(buffer, r.ptr);
}

}  // namespace

DurationPercentiles ComputePercentiles(std::vector<std::int64_t> values) {
  DurationPercentiles p;
  if (values.empty()) return p;
  std::sort(values.begin(), values.end());
  const auto rank = [&](double q) {
    // Nearest rank: the smallest value with at least q of the samples at or below it.
    const auto n = static_cast<double>(values.size());
    const auto k = static_cast<std::size_t>(std::max(1.0, std::ceil(q * n)));
    return values[std::min(k, values.size()) - 1];
  };
  p.p50_ns = rank(0.50);
  p.p99_ns = rank(0.99);
  p.max_ns = values.back();
  p.count = static_cast<std::int64_t>(values.size());
  return p;
}

RunSummary::RunSummary(std::int64_t expected_ticks) {
  if (expected_ticks > 0) {
    costs_.reserve(static_cast<std::size_t>(expected_ticks));
  }
}

void RunSummary::Add(const ServoSample& s) {
  if (ticks_ == 0) first_time_s_ = s.time_s;
  last_time_s_ = s.time_s;
  ++ticks_;
  costs_.push_back(s.tick_cost_ns);
  if (s.period_ns > 0) periods_.push_back(s.period_ns);
  for (int i = 0; i < 3; ++i) HashDouble(s.force_n[i], &hash_);
  if (s.contacts > 0) {
    ++contact_ticks_;
    const double f = s.force_n.norm();
    peak_force_n_ = std::max(peak_force_n_, f);
    force_sum_n_ += f;
  }
  max_contacts_ = std::max(max_contacts_, s.contacts);
  max_penetration_m_ = std::max(max_penetration_m_, s.max_penetration_m);
  full_updates_ += s.full_update;
}

DurationPercentiles RunSummary::period_jitter(double rate_hz) const {
  std::vector<std::int64_t> jitter;
  jitter.reserve(periods_.size());
  const double nominal = 1e9 / rate_hz;
  for (const std::int64_t p : periods_)
    jitter.push_back(static_cast<std::int64_t>(std::llround(std::abs(static_cast<double>(p) - nominal))));
  return ComputePercentiles(std::move(jitter));
}

std::string HashHex(std::uint64_t hash) {
  static const char* kDigits = "0123456789abcdef";
  std::string s(16, '0');
  for (int i = 15; i >= 0; --i) {
    s[i] = kDigits[hash & 0xfu];
    hash >>= 4;
  }
  return s;
}

TraceCsvWriter::~TraceCsvWriter() { Abandon(); }

core::Status TraceCsvWriter::Open(const std::string& path) {
  Abandon();
  path_ = path;
  temp_path_ = path + ".partial";
  file_ = std::fopen(temp_path_.c_str(), "wb");
  if (file_ == nullptr) {
    return core::Status::Error(path + ": cannot write the trace (" + std::strerror(errno) + ")");
  }
  std::fputs(
      "t_s,px_m,py_m,pz_m,qw,qx,qy,qz,fx_n,fy_n,fz_n,raw_fx_n,raw_fy_n,raw_fz_n,tip_x_m,tip_y_m,"
      "tip_z_m,contacts,max_penetration_m,full_update,force_scale,safety_events,tick_cost_ns\n",
      file_);
  row_.reserve(512);
  return core::Status::Ok();
}

void TraceCsvWriter::Write(const ServoSample& s) {
  if (file_ == nullptr) return;
  row_.clear();
  const Eigen::Quaterniond q(s.pose.rotation);
  const double values[] = {s.time_s,           s.pose.position_m.x(), s.pose.position_m.y(),
                           s.pose.position_m.z(), q.w(), q.x(), q.y(), q.z(),
                           s.force_n.x(), s.force_n.y(), s.force_n.z(),
                           s.client_force_n.x(), s.client_force_n.y(), s.client_force_n.z(),
                           s.tip_position_m.x(), s.tip_position_m.y(), s.tip_position_m.z()};
  for (const double v : values) {
    AppendDouble(v, &row_);
    row_ += ',';
  }
  AppendInt(s.contacts, &row_);
  row_ += ',';
  AppendDouble(s.max_penetration_m, &row_);
  row_ += s.full_update ? ",1," : ",0,";
  AppendDouble(s.force_scale, &row_);
  row_ += ',';
  AppendInt(s.safety_events, &row_);
  row_ += ',';
  AppendInt(s.tick_cost_ns, &row_);
  row_ += '\n';
  std::fwrite(row_.data(), 1, row_.size(), file_);
}

core::Status TraceCsvWriter::Close() {
  if (file_ == nullptr) return core::Status::Error(path_ + ": trace was not open");
  const bool write_error = std::ferror(file_) != 0;
  const bool close_error = std::fclose(file_) != 0;
  file_ = nullptr;
  if (write_error || close_error) {
    std::remove(temp_path_.c_str());
    return core::Status::Error(path_ + ": writing the trace failed");
  }
  if (std::rename(temp_path_.c_str(), path_.c_str()) != 0) {
    std::remove(temp_path_.c_str());
    return core::Status::Error(path_ + ": cannot move the trace into place (" + std::strerror(errno) + ")");
  }
  return core::Status::Ok();
}

void TraceCsvWriter::Abandon() {
  if (file_ != nullptr) {
    std::fclose(file_);
    file_ = nullptr;
    std::remove(temp_path_.c_str());
  }
}

}  // namespace pliant::haptics
