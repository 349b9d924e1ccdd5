# Roles and the object segmentation (core/objects): their cost per frame after structure discovery, beside
# structure discovery alone in the same process (docs/objects.md).
discern_cc_benchmark(NAME objects_bench
  SRCS ${CMAKE_CURRENT_LIST_DIR}/objects_bench.cc
  DEPS discern::eval discern::objects discern::structure discern::synth discern::io)
