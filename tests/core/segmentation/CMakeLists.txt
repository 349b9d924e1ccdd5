discern_cc_test(NAME segmentation_test
  SRCS graph_segmentation_test.cc range_graph_test.cc
  DEPS discern::segmentation opencv_imgproc)
