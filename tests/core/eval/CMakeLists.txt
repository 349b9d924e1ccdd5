discern_cc_test(NAME eval_test
  SRCS metrics_test.cc dataset_evaluation_test.cc uois_metrics_test.cc munkres_test.cc
  DEPS discern::eval discern::synth nlohmann_json::nlohmann_json)
