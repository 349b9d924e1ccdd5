// File: tests/testing/sanitizers.h
//
// Whether the test is built with ASan or TSan, and how much slower such a
// build runs, for the tests that bound a time: a bound stretches by
// kSanitizerSlowdown there (the code runs several times slower, and
// LeakSanitizer scans the heap at exit).

#ifndef DISCERN_TESTS_TESTING_SANITIZERS_H_
#define DISCERN_TESTS_TESTING_SANITIZERS_H_

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define DISCERN_TEST_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define DISCERN_TEST_SANITIZED 1
#endif
#endif

namespace discern::testing {

#if defined(DISCERN_TEST_SANITIZED)
inline constexpr double kSanitizerSlowdown = 5.0;
#else
inline constexpr double kSanitizerSlowdown = 1.0;
#endif

}  // namespace discern::testing

#endif  // DISCERN_TESTS_TESTING_SANITIZERS_H_
