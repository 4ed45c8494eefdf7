#pragma once
// Integers grouped by an integer key in [0, num_keys): row k holds the values whose key is k,
// in input order. Built by a counting sort in two linear passes over flat arrays, which beats
// hashing by far for the millions of edges and faces of a scan (no per-entry allocation, few
// cache misses).

#include <cstddef>
#include <vector>

namespace afford {

class KeyedRows {
 public:
  // `key_of(i)` and `value_of(i)` for i in [0, num_items); keys must be in [0, num_keys).
  template <typename KeyOf, typename ValueOf>
  KeyedRows(int num_keys, size_t num_items, KeyOf&& key_of, ValueOf&& value_of)
      : start_(static_cast<size_t>(num_keys) + 1, 0), values_(num_items) {
    for (size_t i = 0; i < num_items; ++i) ++start_[key_of(i) + 1];
    for (int k = 0; k < num_keys; ++k) start_[k + 1] += start_[k];
    std::vector<size_t> next(start_.begin(), start_.end() - 1);
    for (size_t i = 0; i < num_items; ++i) values_[next[key_of(i)]++] = value_of(i);
  }

  int* begin(int key) { return values_.data() + start_[key]; }
  int* end(int key) { return values_.data() + start_[key + 1]; }
  const int* begin(int key) const { return values_.data() + start_[key]; }
  const int* end(int key) const { return values_.data() + start_[key + 1]; }
  int num_keys() const { return static_cast<int>(start_.size()) - 1; }

 private:
  std::vector<size_t> start_;
  std::vector<int> values_;
};

}  // namespace afford
