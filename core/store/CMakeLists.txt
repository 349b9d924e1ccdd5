# The durable model store (SQLite, WAL, synchronous=FULL); see docs/recognition.md.
discern_cc_library(NAME store
  SRCS model_store.cc
  HDRS model_store.h
  DEPS discern::recognition absl::status absl::statusor absl::strings absl::synchronization
  PRIVATE_DEPS SQLite::SQLite3)
