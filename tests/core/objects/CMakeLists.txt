# Roles and the object segmentation: on synthetic scenes with exact ground truth, and cross-validated over the
# mOSD learn set (objects_cv_test asserts the held-out floors; objects_cv runs any grid by hand).
add_library(discern_object_cv STATIC object_cv.cc)
target_link_libraries(discern_object_cv PUBLIC discern::objects discern::eval discern::io discern::structure
                      discern::planes discern::testing absl::span)

discern_cc_test(NAME objects_test
  SRCS object_segmentation_test.cc objects_cv_test.cc
  DEPS discern::objects discern::synth discern::eval discern_object_cv)

add_executable(objects_cv objects_cv_main.cc)
target_link_libraries(objects_cv PRIVATE discern_object_cv discern::synth opencv_imgcodecs)
