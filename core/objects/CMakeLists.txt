# Roles of structures and the object instance segmentation (core/objects/object_segmentation.h): after any
# segmentation pipeline, from the frame's own geometry.
discern_cc_library(NAME objects
  SRCS object_segmentation.cc
  HDRS object_segmentation.h
  DEPS discern::common discern::geometry discern::segmentation absl::status absl::statusor absl::strings absl::time opencv_core
       opencv_imgproc)
