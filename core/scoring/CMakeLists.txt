discern_cc_library(NAME scoring
  HDRS scoring.h
  SRCS scoring.cc
  DEPS discern::regionlets discern::segmentation discern::common absl::status absl::statusor absl::strings
       opencv_core)
