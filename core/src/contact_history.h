#pragma once
// Last tick's contacts, looked up by contact key (the linear contact solve and the co-rotational
// step keep the same kind of history: records in arrival order plus an index sorted by key).

#include <cstdint>
#include <vector>

namespace pliant::core::internal {

/// Index into `records` of the record with `key`, or -1. `order` holds the indices of the first
/// `count` records sorted by key; key 0 (no history) is never found. Binary search, allocation-free.
template <typename Record>
int FindRecordByKey(const std::vector<Record>& records, const std::vector<int>& order, int count,
                    std::uint64_t key) {
  if (key == 0) return -1;
  int lo = 0, hi = count;
  while (lo < hi) {
    const int mid = (lo + hi) / 2;
    if (records[order[mid]].key < key) {
      lo = mid + 1;
    } else {
      hi = mid;
    }
  }
  return (lo < count && records[order[lo]].key == key) ? order[lo] : -1;
}

}  // namespace pliant::core::internal
