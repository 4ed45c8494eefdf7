// A driver for the fuzz targets where libFuzzer is not linked (the g++ build of the test
// suite): runs every seed of CORPUS_DIR, then random mutations of the seeds (bit flips, byte
// changes, cuts, repeats, splices) until SECONDS have passed. A crash or a sanitizer report
// fails the run (the input is saved to ./fuzz-crash-input), and so does an input that runs
// over 10 s (./fuzz-hang-input).
// deploy/fuzz.sh runs the same targets under libFuzzer with coverage guidance.
// Usage: TARGET_replay CORPUS_DIR [SECONDS | --runs N] [SEED]  (the test suite gives a number
// of runs, so that what it tries does not depend on the machine's speed)

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* bytes, size_t size);

namespace {

// The input being run, for the watchdog: an input that takes longer than 10 s is a hang.
const std::string* g_current = nullptr;

// Saves the current input to `path` (async-signal-safe calls only).
void SaveCurrent(const char* path, const char* message, size_t message_size) {
  const int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd >= 0 && g_current != nullptr) {
    (void)!write(fd, g_current->data(), g_current->size());
    close(fd);
  }
  (void)!write(STDERR_FILENO, message, message_size);
}

void OnHang(int) {
  static const char kMessage[] = "fuzz replay: an input ran over 10 s; it is in fuzz-hang-input\n";
  SaveCurrent("fuzz-hang-input", kMessage, sizeof kMessage - 1);
  _exit(1);
}

void OnCrash(int signal_number) {
  static const char kMessage[] = "fuzz replay: an input crashed; it is in fuzz-crash-input\n";
  SaveCurrent("fuzz-crash-input", kMessage, sizeof kMessage - 1);
  ::signal(signal_number, SIG_DFL);
  raise(signal_number);
}

void Run(const std::string& input) {
  g_current = &input;
  alarm(10);
  LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(input.data()), input.size());
  alarm(0);
}

std::string Mutate(const std::vector<std::string>& seeds, std::mt19937_64& random) {
  std::string s = seeds[random() % seeds.size()];
  const int steps = 1 + static_cast<int>(random() % 8);
  for (int i = 0; i < steps; ++i) {
    const size_t at = s.empty() ? 0 : random() % s.size();
    switch (random() % 6) {
      case 0:
        if (!s.empty()) s[at] = static_cast<char>(s[at] ^ (1 << (random() % 8)));
        break;
      case 1:
        if (!s.empty()) s[at] = static_cast<char>(random());
        break;
      case 2:
        s.resize(at);  // cut
        break;
      case 3: {  // repeat a block
        const size_t length = std::min<size_t>(s.size() - at, 1 + random() % 64);
        s.insert(at, s.substr(at, length));
        break;
      }
      case 4: {  // an interesting number
        static const char* kValues[] = {"0",   "-1",       "4294967295",       "1e308",
                                        "nan", "99999999", "\xff\xff\xff\x7f", "\0\0\0\0"};
        s.insert(at, kValues[random() % 8]);
        break;
      }
      default: {  // splice in part of another seed
        const std::string& other = seeds[random() % seeds.size()];
        if (!other.empty()) {
          const size_t from = random() % other.size();
          s.insert(at, other.substr(from, 1 + random() % 128));
        }
        break;
      }
    }
    if (s.size() > (1u << 20)) s.resize(1u << 20);
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR [SECONDS | --runs N] [SEED]\n", argv[0]);
    return 2;
  }
  const bool counted = argc > 3 && std::string(argv[2]) == "--runs";
  const long max_runs = counted ? std::atol(argv[3]) : -1;
  const double seconds = counted ? 1e9 : argc > 2 ? std::atof(argv[2]) : 5;
  const int seed_arg = counted ? 4 : 3;
  std::mt19937_64 random(argc > seed_arg ? std::strtoull(argv[seed_arg], nullptr, 10) : 1);
  std::vector<std::string> seeds;
  for (const auto& entry : std::filesystem::directory_iterator(argv[1])) {
    std::ifstream in(entry.path(), std::ios::binary);
    std::stringstream bytes;
    bytes << in.rdbuf();
    seeds.push_back(bytes.str());
  }
  if (seeds.empty()) {
    std::fprintf(stderr, "%s: no seeds in %s\n", argv[0], argv[1]);
    return 2;
  }
  signal(SIGALRM, OnHang);
  for (int s : {SIGSEGV, SIGABRT, SIGBUS, SIGFPE, SIGILL}) signal(s, OnCrash);
  for (const std::string& seed : seeds) Run(seed);
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  long runs = 0;
  while (std::chrono::steady_clock::now() < end && (max_runs < 0 || runs < max_runs)) {
    Run(Mutate(seeds, random));
    ++runs;
  }
  std::printf("%zu seeds and %ld mutations ran without a crash\n", seeds.size(), runs);
  return 0;
}
