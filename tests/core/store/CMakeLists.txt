# Both back ends run the same tests (store_backends.h): SQLite on a scratch file, PostgreSQL on a real server
# the test binary starts (tests/testing/postgres_server.h).
discern_cc_test(NAME store_test
  SRCS model_store_test.cc model_store_durability_test.cc model_store_full_disk_test.cc
  DEPS discern::store discern::testing_postgres SQLite::SQLite3 PkgConfig::LIBPQ absl::synchronization absl::time)
