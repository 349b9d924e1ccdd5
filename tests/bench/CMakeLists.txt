# Benchmarks (Google Benchmark). Each area adds its own fragment tests/bench/<area>.cmake, so that areas never
# edit the same file.
file(GLOB discern_bench_fragments CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(fragment ${discern_bench_fragments})
  include(${fragment})
endforeach()
