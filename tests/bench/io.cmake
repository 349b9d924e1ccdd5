# core/io benchmarks (docs/io.md has the figures).
discern_cc_benchmark(NAME io_bench
  SRCS ${CMAKE_CURRENT_LIST_DIR}/io_bench.cc
  DEPS discern::io)
