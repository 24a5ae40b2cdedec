// The suites' main: doctest's, with one exit code more. A case that cannot run here (a tool or a
// data set missing) says so through test::available() before its first check; when every case
// that ran passed and one was skipped, the process exits 77, which ctest reports as skipped
// (tests/CMakeLists.txt). A failed check always exits 1, skip or not.
#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>

#include <cstdio>
#include <cstdlib>
#include <string>

namespace {

bool skipped = false;

bool skip_unless(bool present, bool required, const std::string& what) {
  if (present) return true;
  if (required) {
    FAIL_CHECK("required under CI=true, and missing: " << what);
    return false;
  }
  // doctest's own count of the current case's assertions (its run state, visible in this file,
  // which holds doctest's implementation; Debian 12's doctest 2.4.9).
  if (doctest::detail::g_cs->numAssertsCurrentTest_atomic > 0) {
    FAIL_CHECK("a case may skip only before its first check (a skip would hide them): " << what);
    return false;
  }
  MESSAGE("SKIPPED: " << what);
  skipped = true;
  return false;
}

// Counts the cases that start, so that a run that selected none can fail.
std::size_t cases_started = 0;

struct CaseCounter : doctest::IReporter {
  explicit CaseCounter(const doctest::ContextOptions&) {}
  void report_query(const doctest::QueryData&) override {}
  void test_run_start() override {}
  void test_run_end(const doctest::TestRunStats&) override {}
  void test_case_start(const doctest::TestCaseData&) override { ++cases_started; }
  void test_case_reenter(const doctest::TestCaseData&) override {}
  void test_case_end(const doctest::CurrentTestCaseStats&) override {}
  void test_case_exception(const doctest::TestCaseException&) override {}
  void subcase_start(const doctest::SubcaseSignature&) override {}
  void subcase_end() override {}
  void log_assert(const doctest::AssertData&) override {}
  void log_message(const doctest::MessageData&) override {}
  void test_case_skipped(const doctest::TestCaseData&) override {}
};
REGISTER_LISTENER("case-counter", 1, CaseCounter);

}  // namespace

// Declared in support.hpp (not included: this file is built without the library's headers).
namespace lsproj::test {

bool under_ci() {
  const char* ci = std::getenv("CI");
  return ci && std::string(ci) == "true";
}

bool available(bool present, const std::string& what) {
  return skip_unless(present, under_ci(), what);
}

bool runs_here(bool possible, const std::string& what) {
  return skip_unless(possible, false, what);
}

}  // namespace lsproj::test

int main(int argc, char** argv) {
  doctest::Context context(argc, argv);
  const int result = context.run();
  if (context.shouldExit() || result != 0) return result;
  // A filter that selects no case (ctest splits a name at ';', doctest a filter at an unescaped ',')
  // would pass without running anything: that is a failure.
  if (cases_started == 0) {
    std::fprintf(stderr, "no test case matched the filter: nothing ran\n");
    return 1;
  }
  return skipped ? 77 : 0;
}
