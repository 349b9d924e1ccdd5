discern_cc_library(NAME regionlets
  HDRS regionlet.h frame_data.h build_regionlets.h
  SRCS frame_data.cc build_regionlets.cc
  DEPS discern::segmentation discern::geometry discern::common absl::status absl::statusor absl::strings
       opencv_core)
