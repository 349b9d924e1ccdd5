# The model store's registration (Add) on both back ends, PostgreSQL on a real server the benchmark starts
# (tests/testing/postgres_server.h); docs/recognition.md has the figures.
discern_cc_benchmark(NAME store_bench
  SRCS ${CMAKE_CURRENT_LIST_DIR}/store_bench.cc
  DEPS discern::store discern::testing_postgres absl::strings)
target_include_directories(store_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(store_bench PRIVATE GTest::gtest)
