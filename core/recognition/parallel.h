#pragma once
// Internal to core/recognition: work shared over threads.

#include <cstddef>
#include <functional>

namespace afford::recognition_internal {

// Runs work(i, thread) for i in [0, count) on up to `threads` threads (this one included),
// each taking the next i as it finishes one. OpenMP is held to one thread inside them: PCL's
// FFT in the roll histogram opens a team for each 90-bin histogram, whose idle members spin
// while these threads already fill the cores.
void RunInParallel(size_t count, int threads, const std::function<void(size_t, int)>& work);

}  // namespace afford::recognition_internal
