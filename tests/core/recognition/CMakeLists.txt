discern_cc_test(NAME recognition_test
  SRCS object_model_test.cc pose_estimation_test.cc recognizer_test.cc sift_features_test.cc synthetic_recognition_test.cc mosd_recognition_test.cc
  DEPS discern::recognition discern::io opencv_imgcodecs opencv_imgproc opencv_calib3d)
