# Metrics against ground-truth instance labels and their aggregation (see docs/metrics.md).
# nlohmann_json only serialises the summary (ToJson), privately.
discern_cc_library(NAME eval
  SRCS metrics.cc dataset_evaluation.cc
  HDRS metrics.h dataset_evaluation.h
  DEPS discern::common absl::status absl::statusor absl::strings absl::str_format opencv_core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
