# Plane pipeline benchmarks (docs/plane-pipelines.md has the figures).
discern_cc_benchmark(NAME planes_bench
  SRCS ${CMAKE_CURRENT_LIST_DIR}/planes_bench.cc
  DEPS discern::planes discern::synth discern::io)
