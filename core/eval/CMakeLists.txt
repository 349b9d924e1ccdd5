# Metrics against ground-truth instance labels and their aggregation (see docs/metrics.md).
# opencv_imgproc draws the UOIS boundary maps (contours, dilation); nlohmann_json only serialises the summary
# (ToJson); both privately.
discern_cc_library(NAME eval
  SRCS metrics.cc dataset_evaluation.cc uois_metrics.cc internal/munkres.cc
  HDRS metrics.h dataset_evaluation.h uois_metrics.h
  DEPS discern::common absl::status absl::statusor absl::strings absl::str_format opencv_core
  PRIVATE_DEPS nlohmann_json::nlohmann_json opencv_imgproc)
