# Sample client benchmarks: per-frame output and wire costs (docs/client.md has the figures).
if(TARGET discern::client_lib)
  discern_cc_benchmark(NAME client_bench
    SRCS ${CMAKE_CURRENT_LIST_DIR}/client_bench.cc
    DEPS discern::client_lib discern::synth)
endif()
