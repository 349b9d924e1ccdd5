discern_cc_test(NAME store_test
  SRCS model_store_test.cc model_store_durability_test.cc model_store_full_disk_test.cc
  DEPS discern::store SQLite::SQLite3 absl::synchronization)
