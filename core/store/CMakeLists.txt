# The durable model store, two back ends behind one interface: SQLite (WAL, synchronous=FULL; the embedded
# default) and PostgreSQL (libpq); see docs/recognition.md.
discern_cc_library(NAME store
  SRCS model_store.cc model_codec.cc sqlite_model_store.cc postgres_model_store.cc
  HDRS model_store.h model_codec.h sqlite_model_store.h postgres_model_store.h
  DEPS discern::recognition absl::status absl::statusor absl::strings absl::synchronization absl::time
  PRIVATE_DEPS SQLite::SQLite3 PkgConfig::LIBPQ)
