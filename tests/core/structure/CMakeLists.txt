discern_cc_test(NAME structure_test
  SRCS structure_options_test.cc structure_test.cc
  DEPS discern::structure discern::synth)
