# Soak (10 minutes of full-speed streaming, the server's resident memory sampled) and overload (4 x cores
# REAL_TIME streams) benchmarks of the discern-server binary (docs/hardening.md). Run by hand, not by ctest.
if(TARGET discern-server AND TARGET discern_server_lib AND TARGET discern_synth)
  discern_cc_benchmark(NAME soak_bench
    SRCS ${CMAKE_CURRENT_LIST_DIR}/soak_bench.cc
    DEPS discern::server_lib discern::synth PkgConfig::HTTPLIB)
  target_compile_definitions(soak_bench PRIVATE DISCERN_SERVER_BINARY="$<TARGET_FILE:discern-server>")
  add_dependencies(soak_bench discern-server)
endif()
