discern_cc_test(NAME structure_test
  SRCS ranking_test.cc structure_options_test.cc structure_test.cc structure_quality_test.cc
  DEPS discern::structure discern::synth discern::eval discern::io)

# Whole-set evaluation of configurations (mOSD learn set and synthetic scenes); run by hand to tune defaults.
add_executable(structure_eval structure_eval_main.cc)
target_link_libraries(structure_eval PRIVATE discern::structure discern::io discern::synth discern::eval
                      opencv_imgcodecs opencv_imgproc)
