#include "core/store/postgres_model_store.h"

// Implementation notes.
// - libpq only (no libpqxx): every call is a short exchange on one pooled
//   connection; results come back in binary (int4/int8 big-endian, bytea raw),
//   parameters go as text except the bytea blobs.
// - Error mapping by SQLSTATE: 23505 -> kAlreadyExists, 53xxx (53100 disk
//   full) -> kResourceExhausted, class 08, 57P0x, 40001/40P01, 55P03 and a
//   broken connection -> kUnavailable, 25006 -> kFailedPrecondition, 42501 ->
//   kPermissionDenied, XX001/XX002 -> kDataLoss, others kInternal.

#include <endian.h>
#include <libpq-fe.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <functional>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "core/common/status_macros.h"
#include "core/store/model_codec.h"

namespace discern::store {
namespace {

using internal::Decode;
using internal::Encode;
using internal::EncodedView;
using recognition::ObjectModel;
using recognition::TrainingView;

// The NOTIFY channel and the advisory lock key of the schema set-up.
constexpr const char* kChannel = "discern_models";
constexpr int64_t kSchemaLockKey = 0x646973636572;  // "discer"

constexpr const char* kCreateSchema = R"sql(
CREATE TABLE discern_schema_version(version INTEGER NOT NULL);
CREATE TABLE discern_models(
  id BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  label TEXT NOT NULL UNIQUE,
  created_unix_ms BIGINT NOT NULL,
  view_count INTEGER NOT NULL,
  keypoint_count INTEGER NOT NULL);
CREATE TABLE discern_views(
  model_id BIGINT NOT NULL REFERENCES discern_models(id) ON DELETE CASCADE,
  view_index INTEGER NOT NULL,
  image_width INTEGER NOT NULL,
  image_height INTEGER NOT NULL,
  keypoint_count INTEGER NOT NULL,
  keypoints BYTEA NOT NULL,
  descriptors BYTEA NOT NULL,
  outline BYTEA NOT NULL,
  points_3d BYTEA,
  checksum BIGINT NOT NULL,
  PRIMARY KEY(model_id, view_index));
CREATE TABLE discern_revision(
  one BOOLEAN PRIMARY KEY DEFAULT TRUE CHECK (one),
  value BIGINT NOT NULL);
INSERT INTO discern_revision(value) VALUES (0);
CREATE FUNCTION discern_bump_revision() RETURNS trigger LANGUAGE plpgsql AS $$
DECLARE
  r BIGINT;
BEGIN
  UPDATE discern_revision SET value = value + 1 RETURNING value INTO r;
  PERFORM pg_notify('discern_models', r::text);
  RETURN NULL;
END $$;
CREATE CONSTRAINT TRIGGER discern_models_changed
  AFTER INSERT OR UPDATE OR DELETE ON discern_models
  DEFERRABLE INITIALLY DEFERRED FOR EACH ROW
  EXECUTE FUNCTION discern_bump_revision();
CREATE TRIGGER discern_models_truncated AFTER TRUNCATE ON discern_models
  FOR EACH STATEMENT EXECUTE FUNCTION discern_bump_revision();
)sql";

std::string Trimmed(const char* message) {
  std::string s = message == nullptr ? "" : message;
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

// The status for a failed result (or a failed send, `res` null) on `conn`.
absl::Status FromPg(PGconn* conn, const PGresult* res,
                    const std::string& context) {
  const char* state =
      res != nullptr ? PQresultErrorField(res, PG_DIAG_SQLSTATE) : nullptr;
  const std::string sqlstate = state == nullptr ? "" : state;
  std::string text = Trimmed(res != nullptr ? PQresultErrorMessage(res) : "");
  if (text.empty()) text = Trimmed(PQerrorMessage(conn));
  if (absl::StartsWith(text, "ERROR:  ")) text.erase(0, 8);
  const std::string msg =
      absl::StrCat(context, ": ", text,
                   sqlstate.empty() ? "" : absl::StrCat(" (SQLSTATE ", sqlstate, ")"));
  if (PQstatus(conn) == CONNECTION_BAD || sqlstate.empty()) {
    return absl::UnavailableError(
        absl::StrCat("PostgreSQL connection lost: ", msg));
  }
  if (sqlstate == "23505") return absl::AlreadyExistsError(msg);
  if (absl::StartsWith(sqlstate, "23")) return absl::InvalidArgumentError(msg);
  if (sqlstate == "53100")
    return absl::ResourceExhaustedError(
        absl::StrCat("the database's disk is full: ", msg));
  if (absl::StartsWith(sqlstate, "53"))
    return absl::ResourceExhaustedError(msg);
  if (absl::StartsWith(sqlstate, "08") || absl::StartsWith(sqlstate, "57P") ||
      sqlstate == "40001" || sqlstate == "40P01" || sqlstate == "55P03") {
    return absl::UnavailableError(msg);
  }
  if (sqlstate == "25006") return absl::FailedPreconditionError(msg);
  if (sqlstate == "42501") return absl::PermissionDeniedError(msg);
  if (sqlstate == "XX001" || sqlstate == "XX002")
    return absl::DataLossError(msg);
  return absl::InternalError(msg);
}

// A PGresult, cleared on destruction.
class Result {
 public:
  Result() = default;
  explicit Result(PGresult* r) : r_(r) {}
  ~Result() {
    if (r_ != nullptr) PQclear(r_);
  }
  Result(Result&& o) noexcept : r_(std::exchange(o.r_, nullptr)) {}
  Result& operator=(Result&& o) noexcept {
    if (this != &o) {
      if (r_ != nullptr) PQclear(r_);
      r_ = std::exchange(o.r_, nullptr);
    }
    return *this;
  }
  PGresult* get() const { return r_; }
  int rows() const { return PQntuples(r_); }
  bool null(int row, int col) const { return PQgetisnull(r_, row, col) != 0; }
  // Binary-format columns.
  int64_t Int(int row, int col) const {
    const char* v = PQgetvalue(r_, row, col);
    const int len = PQgetlength(r_, row, col);
    if (len == 8) {
      uint64_t x;
      std::memcpy(&x, v, 8);
      return static_cast<int64_t>(be64toh(x));
    }
    if (len == 4) {
      uint32_t x;
      std::memcpy(&x, v, 4);
      return static_cast<int32_t>(be32toh(x));
    }
    if (len == 2) {
      uint16_t x;
      std::memcpy(&x, v, 2);
      return static_cast<int16_t>(be16toh(x));
    }
    return 0;
  }
  std::string Bytes(int row, int col) const {
    return std::string(PQgetvalue(r_, row, col), PQgetlength(r_, row, col));
  }

 private:
  PGresult* r_ = nullptr;
};

// Query parameters: text, or binary for bytea.
class Params {
 public:
  Params& Text(std::string v) {
    storage_.push_back(std::move(v));
    formats_.push_back(0);
    return *this;
  }
  Params& Int(int64_t v) { return Text(std::to_string(v)); }
  Params& Binary(const std::string* v) {  // null for SQL NULL
    binary_.push_back(v);
    storage_.emplace_back();
    formats_.push_back(v == nullptr ? 2 : 1);
    return *this;
  }
  void Finish(std::vector<const char*>* values, std::vector<int>* lengths,
              std::vector<int>* formats) const {
    size_t b = 0;
    for (size_t i = 0; i < storage_.size(); ++i) {
      if (formats_[i] == 0) {
        values->push_back(storage_[i].c_str());
        lengths->push_back(0);
        formats->push_back(0);
      } else {
        const std::string* blob = binary_[b++];
        values->push_back(blob == nullptr ? nullptr : blob->data());
        lengths->push_back(blob == nullptr ? 0 : static_cast<int>(blob->size()));
        formats->push_back(1);
      }
    }
  }

 private:
  std::vector<std::string> storage_;
  std::vector<const std::string*> binary_;
  std::vector<int> formats_;  // 0 text, 1 binary, 2 binary NULL
};

// One connection and what the call has done on it.
struct CallOnConn {
  PGconn* conn = nullptr;
  bool commit_sent = false;  // after this a broken connection leaves the
                             // outcome unknown: no retry

  // A command (no parameters, text); kOk or the error.
  absl::Status Exec(const char* sql) {
    if (absl::StartsWith(sql, "COMMIT")) commit_sent = true;
    Result r(PQexec(conn, sql));
    const ExecStatusType st = PQresultStatus(r.get());
    if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK)
      return FromPg(conn, r.get(), sql);
    return absl::OkStatus();
  }
  // A query with parameters; binary results.
  absl::StatusOr<Result> Query(const char* sql, const Params& params,
                               const char* what) {
    std::vector<const char*> values;
    std::vector<int> lengths, formats;
    params.Finish(&values, &lengths, &formats);
    Result r(PQexecParams(conn, sql, static_cast<int>(values.size()), nullptr,
                          values.data(), lengths.data(), formats.data(),
                          /*resultFormat=*/1));
    const ExecStatusType st = PQresultStatus(r.get());
    if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK)
      return FromPg(conn, r.get(), what);
    return r;
  }
};

struct ConnDeleter {
  void operator()(PGconn* c) const { PQfinish(c); }
};
using Conn = std::unique_ptr<PGconn, ConnDeleter>;

}  // namespace

struct PostgresModelStore::Impl {
  std::string uri;
  ModelStoreOptions options;

  // --- connections for the calls
  absl::Mutex mu;
  std::vector<Conn> idle ABSL_GUARDED_BY(mu);
  int open ABSL_GUARDED_BY(mu) = 0;  // idle + in use + being connected
  absl::Time next_attempt ABSL_GUARDED_BY(mu) = absl::InfinitePast();
  absl::Duration backoff ABSL_GUARDED_BY(mu) = absl::ZeroDuration();
  std::string last_error ABSL_GUARDED_BY(mu);

  // --- the LISTEN connection (WaitForChange)
  absl::Mutex listen_mu;
  Conn listen ABSL_GUARDED_BY(listen_mu);
  absl::Time listen_next_attempt ABSL_GUARDED_BY(listen_mu) =
      absl::InfinitePast();
  absl::Duration listen_backoff ABSL_GUARDED_BY(listen_mu) =
      absl::ZeroDuration();
  int cancel_fd = -1;  // eventfd, readable once CancelWait was called

  ~Impl() {
    if (cancel_fd >= 0) close(cancel_fd);
  }

  static absl::Duration NextBackoff(absl::Duration b) {
    return b == absl::ZeroDuration()
               ? absl::Milliseconds(100)
               : std::min(b * 2, absl::Seconds(5));
  }

  // A new connection with the per-connection settings applied.
  absl::StatusOr<Conn> Connect() const {
    std::vector<const char*> keys, values;
    const std::string timeout = std::to_string(options.connect_timeout_s);
    // Before dbname, so that the URI's own values win.
    keys.push_back("connect_timeout");
    values.push_back(timeout.c_str());
    keys.push_back("application_name");
    values.push_back("discern-server");
    keys.push_back("keepalives_idle");
    values.push_back("10");
    keys.push_back("keepalives_interval");
    values.push_back("5");
    keys.push_back("keepalives_count");
    values.push_back("3");
    if (!options.password.empty()) {
      keys.push_back("password");
      values.push_back(options.password.c_str());
    }
    keys.push_back("dbname");
    values.push_back(uri.c_str());
    keys.push_back(nullptr);
    values.push_back(nullptr);
    Conn c(PQconnectdbParams(keys.data(), values.data(), /*expand_dbname=*/1));
    if (c == nullptr) return absl::ResourceExhaustedError("libpq: out of memory");
    if (PQstatus(c.get()) != CONNECTION_OK) {
      return absl::UnavailableError(
          absl::StrCat("cannot connect to PostgreSQL (",
                       MaskPassword(uri), "): ", Trimmed(PQerrorMessage(c.get()))));
    }
    CallOnConn s{c.get()};
    // Durable COMMIT whatever the server's default; lock waits bounded like
    // SQLite's busy timeout; quiet notices.
    DISCERN_RETURN_IF_ERROR(s.Exec("SET synchronous_commit = on"));
    DISCERN_RETURN_IF_ERROR(s.Exec("SET client_min_messages = warning"));
    DISCERN_RETURN_IF_ERROR(s.Exec(
        absl::StrCat("SET lock_timeout = ", options.busy_timeout_ms).c_str()));
    if (options.read_only) {
      DISCERN_RETURN_IF_ERROR(
          s.Exec("SET default_transaction_read_only = on"));
    }
    return c;
  }

  // A connection for one call: an idle one, or a new one unless the last
  // attempt failed less than the back-off ago. `fresh` tells which.
  absl::StatusOr<Conn> Acquire(bool* fresh) {
    {
      absl::MutexLock lock(&mu);
      auto can_go = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
        return !idle.empty() || open < options.pool_size;
      };
      if (!mu.AwaitWithTimeout(absl::Condition(&can_go),
                               absl::Milliseconds(options.busy_timeout_ms))) {
        return absl::UnavailableError(absl::StrCat(
            "all ", options.pool_size,
            " PostgreSQL connections stayed busy for busy_timeout_ms (",
            options.busy_timeout_ms, " ms)"));
      }
      if (!idle.empty()) {
        Conn c = std::move(idle.back());
        idle.pop_back();
        *fresh = false;
        return c;
      }
      const absl::Time now = absl::Now();
      if (now < next_attempt) {
        return absl::UnavailableError(absl::StrCat(
            last_error, "; next connection attempt in ",
            absl::FormatDuration(absl::Trunc(next_attempt - now,
                                              absl::Milliseconds(1)))));
      }
      ++open;
    }
    absl::StatusOr<Conn> c = Connect();
    absl::MutexLock lock(&mu);
    if (!c.ok()) {
      --open;
      backoff = NextBackoff(backoff);
      next_attempt = absl::Now() + backoff;
      last_error = std::string(c.status().message());
      return c.status();
    }
    backoff = absl::ZeroDuration();
    next_attempt = absl::InfinitePast();
    *fresh = true;
    return c;
  }

  // Returns `c` to the pool; a broken one is dropped with every idle one.
  void Release(Conn c) {
    absl::MutexLock lock(&mu);
    if (PQstatus(c.get()) != CONNECTION_OK ||
        PQtransactionStatus(c.get()) != PQTRANS_IDLE) {
      --open;
      open -= static_cast<int>(idle.size());
      idle.clear();
      return;
    }
    idle.push_back(std::move(c));
  }

  // Runs `fn` on a pooled connection; once more on a fresh connection when
  // the first one (an idle, possibly stale one) broke before a COMMIT was sent.
  template <typename Fn>
  auto Run(Fn fn) -> decltype(fn(std::declval<CallOnConn&>())) {
    for (int attempt = 0;; ++attempt) {
      bool fresh = false;
      absl::StatusOr<Conn> c = Acquire(&fresh);
      if (!c.ok()) return c.status();
      CallOnConn s{c->get()};
      auto out = fn(s);
      const bool broken = PQstatus(c->get()) != CONNECTION_OK;
      if (!broken && PQtransactionStatus(c->get()) != PQTRANS_IDLE) {
        Result(PQexec(c->get(), "ROLLBACK"));
      }
      Release(*std::move(c));
      if (broken && !fresh && !s.commit_sent && attempt == 0) continue;
      return out;
    }
  }

  // Opens the LISTEN connection; false when it cannot (back-off set).
  bool ConnectListener() ABSL_EXCLUSIVE_LOCKS_REQUIRED(listen_mu) {
    absl::StatusOr<Conn> c = Connect();
    if (c.ok()) {
      CallOnConn s{c->get()};
      if (s.Exec(absl::StrCat("LISTEN ", kChannel).c_str()).ok()) {
        listen = *std::move(c);
        listen_backoff = absl::ZeroDuration();
        return true;
      }
    }
    listen_backoff = NextBackoff(listen_backoff);
    listen_next_attempt = absl::Now() + listen_backoff;
    return false;
  }

  // Waits for the cancel fd or `fd` (-1: none) to be readable, up to `timeout`.
  // 1 = fd readable, 0 = timeout, -1 = cancelled.
  int WaitReadable(int fd, absl::Duration timeout) const {
    pollfd fds[2] = {{cancel_fd, POLLIN, 0}, {fd, POLLIN, 0}};
    const int ms = static_cast<int>(std::clamp<int64_t>(
        absl::ToInt64Milliseconds(timeout), 0, 1 << 30));
    const int n = poll(fds, fd >= 0 ? 2 : 1, ms);
    if (n <= 0) return 0;
    if (fds[0].revents != 0) return -1;
    return 1;
  }
};

std::string PostgresModelStore::MaskPassword(const std::string& uri) {
  std::string out = uri;
  // userinfo: scheme://user:password@host
  const size_t scheme = out.find("://");
  if (scheme != std::string::npos) {
    const size_t start = scheme + 3;
    const size_t end = out.find_first_of("/?", start);
    const size_t at = out.rfind('@', end == std::string::npos ? out.size() : end);
    if (at != std::string::npos && at >= start) {
      const size_t colon = out.find(':', start);
      if (colon != std::string::npos && colon < at)
        out.replace(colon + 1, at - colon - 1, "***");
    }
  }
  // query parameter: ...password=secret&...
  for (size_t pos = out.find("password="); pos != std::string::npos;
       pos = out.find("password=", pos + 1)) {
    const size_t v = pos + 9;
    const size_t end = out.find('&', v);
    out.replace(v, (end == std::string::npos ? out.size() : end) - v, "***");
  }
  return out;
}

PostgresModelStore::PostgresModelStore(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl)) {}

PostgresModelStore::~PostgresModelStore() = default;

std::string PostgresModelStore::Describe() const {
  return MaskPassword(impl_->uri);
}

namespace {

// Creates the schema in an empty database, or checks (and migrates) the
// version of an existing one; under an advisory lock so that replicas starting
// at once do not race.
absl::Status EnsureSchema(CallOnConn& s, bool read_only) {
  DISCERN_RETURN_IF_ERROR(s.Exec("BEGIN"));
  if (!read_only) {
    DISCERN_RETURN_IF_ERROR(
        s.Query("SELECT pg_advisory_xact_lock($1)", Params().Int(kSchemaLockKey),
                "schema lock")
            .status());
  }
  DISCERN_ASSIGN_OR_RETURN(
      Result tables,
      s.Query("SELECT (to_regclass('discern_schema_version') IS NOT NULL)::int,"
              " (to_regclass('discern_models') IS NOT NULL)::int",
              Params(), "schema lookup"));
  const bool has_version = tables.Int(0, 0) != 0;
  const bool has_models = tables.Int(0, 1) != 0;
  if (!has_version) {
    if (has_models) {
      return absl::FailedPreconditionError(
          "the database has a table \"discern_models\" but no "
          "\"discern_schema_version\": not a discern model store");
    }
    if (read_only) {
      return absl::FailedPreconditionError(
          "the read-only database has no model store schema");
    }
    DISCERN_RETURN_IF_ERROR(s.Exec(kCreateSchema));
    DISCERN_RETURN_IF_ERROR(
        s.Query("INSERT INTO discern_schema_version VALUES ($1)",
                Params().Int(kSchemaVersion), "schema version")
            .status());
    return s.Exec("COMMIT");
  }
  DISCERN_ASSIGN_OR_RETURN(
      Result version,
      s.Query("SELECT coalesce(max(version), 0) FROM discern_schema_version",
              Params(), "schema version"));
  const int64_t v = version.Int(0, 0);
  if (v > kSchemaVersion) {
    return absl::FailedPreconditionError(
        absl::StrCat("the model store has schema version ", v,
                     ", newer than this build's ", kSchemaVersion));
  }
  if (v < 2) {
    // The PostgreSQL schema started at version 2 (with the revision counter):
    // migrations from here on go in this place, one step per version.
    return absl::DataLossError(absl::StrCat(
        "the model store's discern_schema_version holds ", v,
        " (expected 2 to ", kSchemaVersion, ")"));
  }
  return s.Exec("COMMIT");
}

}  // namespace

absl::StatusOr<std::unique_ptr<ModelStore>> PostgresModelStore::Open(
    const std::string& uri, const ModelStoreOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(options));
  auto impl = std::make_unique<Impl>();
  impl->uri = uri;
  impl->options = options;
  impl->cancel_fd = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (impl->cancel_fd < 0)
    return absl::InternalError("eventfd failed for the change watcher");
  DISCERN_RETURN_IF_ERROR(impl->Run([&](CallOnConn& s) {
    return EnsureSchema(s, options.read_only);
  }));
  auto store = std::unique_ptr<PostgresModelStore>(
      new PostgresModelStore(std::move(impl)));
  if (options.verify_on_open) {
    DISCERN_ASSIGN_OR_RETURN(std::string check, store->IntegrityCheck());
    if (check != "ok") {
      return absl::DataLossError(absl::StrCat("the integrity check of ",
                                              store->Describe(),
                                              " failed: ", check));
    }
  }
  return std::unique_ptr<ModelStore>(std::move(store));
}

absl::StatusOr<int64_t> PostgresModelStore::Add(const ObjectModel& model) {
  DISCERN_RETURN_IF_ERROR(ValidateLabel(model.label));
  DISCERN_RETURN_IF_ERROR(recognition::Validate(model));
  if (impl_->options.read_only)
    return absl::FailedPreconditionError("the store is read-only");
  std::vector<EncodedView> encoded;
  for (const TrainingView& v : model.views) encoded.push_back(Encode(v));
  const int64_t now_ms = internal::NowUnixMs();
  const int64_t max_size = impl_->options.max_size_bytes;
  return impl_->Run([&](CallOnConn& s) -> absl::StatusOr<int64_t> {
    DISCERN_RETURN_IF_ERROR(s.Exec("BEGIN"));
    absl::StatusOr<Result> ins = s.Query(
        "INSERT INTO discern_models(label, created_unix_ms, view_count, "
        "keypoint_count) VALUES ($1, $2, $3, $4) RETURNING id",
        Params()
            .Text(model.label)
            .Int(now_ms)
            .Int(static_cast<int64_t>(model.views.size()))
            .Int(model.KeypointCount()),
        "insert model");
    if (!ins.ok()) {
      if (ins.status().code() == absl::StatusCode::kAlreadyExists) {
        return absl::AlreadyExistsError(absl::StrCat(
            "a model labelled \"", model.label, "\" already exists"));
      }
      return ins.status();
    }
    const int64_t id = ins->Int(0, 0);
    for (size_t i = 0; i < encoded.size(); ++i) {
      const EncodedView& e = encoded[i];
      DISCERN_RETURN_IF_ERROR(
          s.Query("INSERT INTO discern_views(model_id, view_index, "
                  "image_width, image_height, keypoint_count, keypoints, "
                  "descriptors, outline, points_3d, checksum) VALUES ($1, $2, "
                  "$3, $4, $5, $6, $7, $8, $9, $10)",
                  Params()
                      .Int(id)
                      .Int(static_cast<int64_t>(i))
                      .Int(e.width)
                      .Int(e.height)
                      .Int(e.count)
                      .Binary(&e.keypoints)
                      .Binary(&e.descriptors)
                      .Binary(&e.outline)
                      .Binary(e.points.empty() ? nullptr : &e.points)
                      .Int(e.checksum),
                  "insert view")
              .status());
    }
    if (max_size > 0) {
      DISCERN_ASSIGN_OR_RETURN(
          Result size,
          s.Query("SELECT coalesce(sum(octet_length(keypoints) + "
                  "octet_length(descriptors) + octet_length(outline) + "
                  "coalesce(octet_length(points_3d), 0)), 0)::int8 FROM "
                  "discern_views",
                  Params(), "store size"));
      if (size.Int(0, 0) > max_size) {
        return absl::ResourceExhaustedError(absl::StrCat(
            "the model store is full: ", size.Int(0, 0),
            " bytes of views with this model, max_size_bytes is ", max_size));
      }
    }
    DISCERN_RETURN_IF_ERROR(s.Exec("COMMIT"));
    return id;
  });
}

absl::StatusOr<ModelListing> PostgresModelStore::ListWithRevision() const {
  return impl_->Run([&](CallOnConn& s) -> absl::StatusOr<ModelListing> {
    // One statement: one snapshot for the revision and the models.
    DISCERN_ASSIGN_OR_RETURN(
        Result r,
        s.Query("SELECT r.value, m.id, m.label, m.view_count, "
                "m.keypoint_count, m.created_unix_ms FROM discern_revision r "
                "LEFT JOIN discern_models m ON true ORDER BY m.id",
                Params(), "list models"));
    ModelListing out;
    for (int i = 0; i < r.rows(); ++i) {
      out.revision = r.Int(i, 0);
      if (r.null(i, 1)) continue;
      out.models.push_back({r.Int(i, 1), r.Bytes(i, 2),
                            static_cast<int>(r.Int(i, 3)),
                            static_cast<int>(r.Int(i, 4)), r.Int(i, 5)});
    }
    if (r.rows() == 0)
      return absl::DataLossError("the discern_revision table is empty");
    return out;
  });
}

absl::StatusOr<ObjectModel> PostgresModelStore::Get(int64_t id) const {
  return impl_->Run([&](CallOnConn& s) -> absl::StatusOr<ObjectModel> {
    DISCERN_ASSIGN_OR_RETURN(
        Result r,
        s.Query("SELECT m.label, m.view_count, v.view_index, v.image_width, "
                "v.image_height, v.keypoint_count, v.keypoints, "
                "v.descriptors, v.outline, v.points_3d, v.checksum FROM "
                "discern_models m LEFT JOIN discern_views v ON v.model_id = "
                "m.id WHERE m.id = $1 ORDER BY v.view_index",
                Params().Int(id), "get model"));
    if (r.rows() == 0)
      return absl::NotFoundError(absl::StrCat("no model with id ", id));
    ObjectModel model;
    model.id = id;
    model.label = r.Bytes(0, 0);
    const int64_t view_count = r.Int(0, 1);
    for (int i = 0; i < r.rows(); ++i) {
      if (r.null(i, 2)) continue;  // a model without views
      EncodedView e;
      const int view_index = static_cast<int>(r.Int(i, 2));
      e.width = static_cast<int>(r.Int(i, 3));
      e.height = static_cast<int>(r.Int(i, 4));
      e.count = static_cast<int>(r.Int(i, 5));
      e.keypoints = r.Bytes(i, 6);
      e.descriptors = r.Bytes(i, 7);
      e.outline = r.Bytes(i, 8);
      if (!r.null(i, 9)) e.points = r.Bytes(i, 9);
      e.checksum = r.Int(i, 10);
      DISCERN_ASSIGN_OR_RETURN(TrainingView v, Decode(e, id, view_index));
      model.views.push_back(std::move(v));
    }
    if (static_cast<int64_t>(model.views.size()) != view_count) {
      return absl::DataLossError(
          absl::StrCat("model ", id, " should have ", view_count,
                       " views, the store holds ", model.views.size()));
    }
    return model;
  });
}

absl::Status PostgresModelStore::Rename(int64_t id, const std::string& label) {
  DISCERN_RETURN_IF_ERROR(ValidateLabel(label));
  if (impl_->options.read_only)
    return absl::FailedPreconditionError("the store is read-only");
  return impl_->Run([&](CallOnConn& s) -> absl::Status {
    absl::StatusOr<Result> r =
        s.Query("UPDATE discern_models SET label = $1 WHERE id = $2",
                Params().Text(label).Int(id), "rename model");
    if (!r.ok()) {
      if (r.status().code() == absl::StatusCode::kAlreadyExists) {
        return absl::AlreadyExistsError(
            absl::StrCat("a model labelled \"", label, "\" already exists"));
      }
      return r.status();
    }
    if (std::string(PQcmdTuples(r->get())) == "0")
      return absl::NotFoundError(absl::StrCat("no model with id ", id));
    return absl::OkStatus();
  });
}

absl::Status PostgresModelStore::Delete(int64_t id) {
  if (impl_->options.read_only)
    return absl::FailedPreconditionError("the store is read-only");
  return impl_->Run([&](CallOnConn& s) -> absl::Status {
    // One statement (the views go by ON DELETE CASCADE): one transaction.
    DISCERN_ASSIGN_OR_RETURN(
        Result r,
        s.Query("DELETE FROM discern_models WHERE id = $1", Params().Int(id),
                "delete model"));
    if (std::string(PQcmdTuples(r.get())) == "0")
      return absl::NotFoundError(absl::StrCat("no model with id ", id));
    return absl::OkStatus();
  });
}

absl::StatusOr<std::string> PostgresModelStore::IntegrityCheck() const {
  return impl_->Run([&](CallOnConn& s) -> absl::StatusOr<std::string> {
    DISCERN_ASSIGN_OR_RETURN(
        Result r,
        s.Query("SELECT m.id, m.view_count, count(v.model_id)::int8 FROM "
                "discern_models m LEFT JOIN discern_views v ON v.model_id = "
                "m.id GROUP BY m.id HAVING count(v.model_id) <> m.view_count "
                "ORDER BY m.id",
                Params(), "integrity check"));
    std::string out;
    for (int i = 0; i < r.rows(); ++i) {
      if (!out.empty()) out += "\n";
      absl::StrAppend(&out, "model ", r.Int(i, 0), " should have ",
                      r.Int(i, 1), " views, the store holds ", r.Int(i, 2));
    }
    return out.empty() ? "ok" : out;
  });
}

absl::StatusOr<int> PostgresModelStore::SchemaVersion() const {
  return impl_->Run([&](CallOnConn& s) -> absl::StatusOr<int> {
    DISCERN_ASSIGN_OR_RETURN(
        Result r,
        s.Query("SELECT max(version) FROM discern_schema_version", Params(),
                "schema version"));
    if (r.rows() == 0 || r.null(0, 0))
      return absl::DataLossError("the schema_version table is empty");
    return static_cast<int>(r.Int(0, 0));
  });
}

absl::StatusOr<int64_t> PostgresModelStore::Revision() const {
  return impl_->Run([&](CallOnConn& s) -> absl::StatusOr<int64_t> {
    DISCERN_ASSIGN_OR_RETURN(
        Result r,
        s.Query("SELECT value FROM discern_revision", Params(), "revision"));
    if (r.rows() == 0)
      return absl::DataLossError("the discern_revision table is empty");
    return r.Int(0, 0);
  });
}

bool PostgresModelStore::WaitForChange(absl::Duration timeout) {
  Impl& d = *impl_;
  absl::MutexLock lock(&d.listen_mu);
  const absl::Time end = absl::Now() + timeout;
  if (d.listen == nullptr) {
    const absl::Time now = absl::Now();
    if (now < d.listen_next_attempt) {
      d.WaitReadable(-1, std::min(end, d.listen_next_attempt) - now);
      return false;
    }
    // (Re)connected: the caller catches up on whatever it missed meanwhile.
    return d.ConnectListener();
  }
  PGconn* c = d.listen.get();
  while (true) {
    if (PQconsumeInput(c) == 0 || PQstatus(c) != CONNECTION_OK) {
      d.listen.reset();
      d.listen_backoff = absl::ZeroDuration();
      d.listen_next_attempt = absl::InfinitePast();
      return false;
    }
    bool notified = false;
    while (PGnotify* n = PQnotifies(c)) {
      notified = true;
      PQfreemem(n);
    }
    if (notified) return true;
    const absl::Time now = absl::Now();
    if (now >= end) return false;
    const int ready = d.WaitReadable(PQsocket(c), end - now);
    if (ready <= 0) return false;
  }
}

void PostgresModelStore::CancelWait() {
  const uint64_t one = 1;
  (void)!write(impl_->cancel_fd, &one, sizeof(one));
}

}  // namespace discern::store
