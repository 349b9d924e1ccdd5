discern_cc_library(NAME structure
  HDRS structure.h structure_options.h ranking.h internal/options_internal.h
  SRCS structure.cc structure_options.cc ranking.cc
  DEPS discern::scoring discern::regionlets discern::segmentation discern::geometry discern::common
       absl::status absl::statusor absl::strings opencv_core)
