// File: core/planes/internal/key_index.h
//
// A small open-addressing map from 64-bit cell keys to dense ids, for voxel
// grids and neighbourhood grids (several times faster than std::unordered_map
// on hundreds of thousands of points).

#ifndef DISCERN_CORE_PLANES_INTERNAL_KEY_INDEX_H_
#define DISCERN_CORE_PLANES_INTERNAL_KEY_INDEX_H_

#include <cstdint>
#include <vector>

namespace discern::planes_internal {

class KeyIndex {
 public:
  // Room for `expected` keys without rehashing (it grows when needed).
  explicit KeyIndex(size_t expected) { Reset(expected); }

  // The id of `key`, inserting it with the next dense id (size() before the
  // call) when absent.
  int FindOrInsert(uint64_t key) {
    if (2 * (size_ + 1) > keys_.size()) Grow();
    size_t slot = Slot(key);
    while (ids_[slot] >= 0) {
      if (keys_[slot] == key) return ids_[slot];
      slot = (slot + 1) & mask_;
    }
    keys_[slot] = key;
    ids_[slot] = static_cast<int>(size_);
    return static_cast<int>(size_++);
  }

  // The id of `key`, or -1.
  int Find(uint64_t key) const {
    size_t slot = Slot(key);
    while (ids_[slot] >= 0) {
      if (keys_[slot] == key) return ids_[slot];
      slot = (slot + 1) & mask_;
    }
    return -1;
  }

  size_t size() const { return size_; }

 private:
  void Reset(size_t expected) {
    size_t cap = 16;
    while (cap < 2 * expected + 2) cap <<= 1;
    keys_.assign(cap, 0);
    ids_.assign(cap, -1);
    mask_ = cap - 1;
    size_ = 0;
  }
  void Grow() {
    std::vector<uint64_t> keys = std::move(keys_);
    std::vector<int> ids = std::move(ids_);
    const size_t n = size_;
    Reset(keys.size());
    for (size_t s = 0; s < keys.size(); ++s) {
      if (ids[s] < 0) continue;
      size_t slot = Slot(keys[s]);
      while (ids_[slot] >= 0) slot = (slot + 1) & mask_;
      keys_[slot] = keys[s];
      ids_[slot] = ids[s];
    }
    size_ = n;
  }
  size_t Slot(uint64_t key) const {
    return static_cast<size_t>((key * 0x9E3779B97F4A7C15ull) >> 20) & mask_;
  }

  std::vector<uint64_t> keys_;
  std::vector<int> ids_;
  size_t mask_ = 0;
  size_t size_ = 0;
};

// A key for the integer cell (x, y, z), each coordinate wrapped to 21 bits.
inline uint64_t CellKey(int64_t x, int64_t y, int64_t z) {
  constexpr int64_t kOffset = int64_t{1} << 20;
  return ((static_cast<uint64_t>(x + kOffset) & 0x1fffff) << 42) |
         ((static_cast<uint64_t>(y + kOffset) & 0x1fffff) << 21) |
         (static_cast<uint64_t>(z + kOffset) & 0x1fffff);
}

}  // namespace discern::planes_internal

#endif  // DISCERN_CORE_PLANES_INTERNAL_KEY_INDEX_H_
