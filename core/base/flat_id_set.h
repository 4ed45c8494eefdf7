#pragma once
// An open-addressing set of ids into some caller-owned array, hashed and compared through the
// items they name. Registration pushes millions of vertices and edges through such sets: one
// flat allocation instead of a node per entry (std::unordered_map spent most of the import
// time in malloc). Not thread-safe; ids must be non-negative.

#include <cstdint>
#include <vector>

namespace afford {

class FlatIdSet {
 public:
  explicit FlatIdSet(size_t expected) {
    size_t capacity = 16;
    while (capacity < 2 * expected) capacity <<= 1;
    slots_.assign(capacity, -1);
  }

  // Returns the stored id whose item `equal` accepts, or stores `id` and returns it.
  template <typename Equal>
  int FindOrInsert(uint64_t hash, int id, Equal&& equal) {
    const size_t mask = slots_.size() - 1;
    for (size_t i = hash & mask;; i = (i + 1) & mask) {
      if (slots_[i] < 0) {
        slots_[i] = id;
        return id;
      }
      if (equal(slots_[i])) return slots_[i];
    }
  }

 private:
  std::vector<int> slots_;
};

// FNV-1a step with an extra shift, good enough to spread float bit patterns and indices.
inline uint64_t HashMix(uint64_t h, uint64_t bits) {
  h = (h ^ bits) * 1099511628211ull;
  return h ^ (h >> 29);
}
inline constexpr uint64_t kHashSeed = 1469598103934665603ull;

}  // namespace afford
