#include "core/recognition/parallel.h"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

namespace afford::recognition_internal {

void RunInParallel(size_t count, int threads, const std::function<void(size_t, int)>& work) {
  const int used = std::max(1, std::min<int>(threads, static_cast<int>(count)));
  std::atomic<size_t> next{0};
  auto run = [&](int thread) {
    omp_set_num_threads(1);
    for (size_t i = next++; i < count; i = next++) work(i, thread);
  };
  std::vector<std::thread> workers;
  for (int t = 1; t < used; ++t) workers.emplace_back(run, t);
  run(0);
  for (std::thread& w : workers) w.join();
}

}  // namespace afford::recognition_internal
