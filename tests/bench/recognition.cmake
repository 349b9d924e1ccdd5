# Recognition and model store benchmarks (docs/recognition.md has the figures).
discern_cc_benchmark(NAME recognition_bench
  SRCS ${CMAKE_CURRENT_LIST_DIR}/recognition_bench.cc
  DEPS discern::recognition discern::store opencv_imgproc opencv_calib3d)
