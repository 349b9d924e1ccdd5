# The plane pipelines: options, internals (Hough, mean shift), synthetic scenes, and the whole mOSD learn set.
discern_cc_test(NAME planes_test
  SRCS options_test.cc internals_test.cc synthetic_test.cc mosd_data_test.cc
  DEPS discern::planes discern::synth discern::io discern::eval discern::geometry)
