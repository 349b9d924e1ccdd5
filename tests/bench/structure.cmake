# Structure discovery benchmarks (docs/performance.md, docs/structure-discovery.md); OpenCV's ximgproc
# GraphSegmentation is the reference for the shared-edge-list FH.
discern_cc_benchmark(NAME structure_bench
  SRCS ${CMAKE_CURRENT_LIST_DIR}/structure_bench.cc
  DEPS discern::eval discern::structure discern::regionlets discern::segmentation discern::synth discern::io opencv_ximgproc)
