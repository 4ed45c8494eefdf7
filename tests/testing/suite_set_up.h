#pragma once
// GoogleTest skips every test of a suite whose SetUpTestSuite fails, and ctest counts a skipped
// test as neither passed nor failed: a suite whose server did not start would leave the run
// green. A suite's set-up runs inside SuiteSetUp::Run, which keeps its failures instead, and the
// fixture's SetUp fails each test with them.

#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <functional>
#include <string>

namespace afford::testing {

class SuiteSetUp {
 public:
  // Runs `set_up` (its ASSERTs end it early, as they would SetUpTestSuite), keeping what failed.
  void Run(const std::function<void()>& set_up) {
    ::testing::TestPartResultArray results;
    {
      ::testing::ScopedFakeTestPartResultReporter reporter(
          ::testing::ScopedFakeTestPartResultReporter::INTERCEPT_ONLY_CURRENT_THREAD, &results);
      set_up();
    }
    failures_.clear();
    for (int i = 0; i < results.size(); ++i) {
      const ::testing::TestPartResult& r = results.GetTestPartResult(i);
      if (!r.failed()) continue;
      failures_ += std::string(r.file_name() ? r.file_name() : "") + ":" +
                   std::to_string(r.line_number()) + ": " + r.message() + "\n";
    }
  }
  bool ok() const { return failures_.empty(); }
  const std::string& failures() const { return failures_; }

 private:
  std::string failures_;
};

}  // namespace afford::testing
