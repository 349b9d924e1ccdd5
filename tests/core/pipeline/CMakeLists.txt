if(TARGET discern_pipeline AND TARGET discern_synth)
  discern_cc_test(NAME pipeline_test
    SRCS pipeline_test.cc
    DEPS discern::pipeline discern::synth discern::recognition discern::store
    LABELS server)
  discern_cc_test(NAME cancellation_test
    SRCS cancellation_test.cc
    DEPS discern::pipeline discern::synth
    LABELS server)
endif()
