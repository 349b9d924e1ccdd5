discern_cc_test(NAME scoring_test
  SRCS scoring_test.cc
  DEPS discern::scoring discern::regionlets)
