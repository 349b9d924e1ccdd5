discern_cc_test(NAME synth_test
  SRCS scene_generator_test.cc sequence_generator_test.cc clutter_generator_test.cc
       convex_distance_test.cc
  DEPS discern::synth discern::geometry)
