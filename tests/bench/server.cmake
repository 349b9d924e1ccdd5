# discern-server over loopback: streams (1, 4, 16) throughput and latency, and the transport's share per frame.
if(TARGET discern_server_lib AND TARGET discern_synth)
  discern_cc_benchmark(NAME server_bench
    SRCS ${CMAKE_CURRENT_LIST_DIR}/server_bench.cc
    DEPS discern::server_lib discern::synth)
endif()
