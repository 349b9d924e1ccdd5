discern_cc_library(NAME segmentation
  HDRS graph_segmentation.h image_graph.h range_graph.h parallel.h
  SRCS graph_segmentation.cc image_graph.cc range_graph.cc
  DEPS discern::common Threads::Threads absl::status absl::statusor absl::strings opencv_core
  PRIVATE_DEPS opencv_imgproc ${PCL_LIBRARIES})
