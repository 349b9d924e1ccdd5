discern_cc_test(NAME regionlets_test
  SRCS regionlets_test.cc
  DEPS discern::regionlets discern::synth)
