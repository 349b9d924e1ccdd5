// File: tests/testing/postgres_server.h
//
// A real PostgreSQL server for a test: a fresh cluster (initdb) in a temporary
// directory, started with pg_ctl, listening on a Unix socket in that directory
// and on 127.0.0.1 at a free port, trust authentication for the superuser
// "discern_test", fsync on (the durability tests mean it). Debian's packages
// (postgresql, scripts/install_deps.sh) put the programs in
// /usr/lib/postgresql/<version>/bin; DISCERN_PG_BINDIR overrides.
//
// PostgreSQL refuses to run as root, so under root initdb, pg_ctl and the
// server run as an unprivileged system user (`postgres` when it exists, else
// `nobody`) through setpriv; the directory is given to that user.
//
//   std::string why;
//   std::unique_ptr<PostgresServer> pg = PostgresServer::Start(&why);
//   if (pg == nullptr) DISCERN_SKIP_OR_FAIL_WITHOUT_POSTGRES(why);
//   ASSERT_OK(pg->CreateDatabase("models"));
//   ModelStore::Open(pg->Uri("models"));
//
// A reaper process (in a process group of its own, setsid) stops the server and removes the
// directory when the test process ends without doing so itself (a crash,
// ctest's timeout).
//
// Where PostgreSQL cannot start the tests skip, saying why; under CI (CI=true
// or DISCERN_REQUIRE_POSTGRES=1) they fail instead, so that CI cannot pass
// without having run them.

#ifndef DISCERN_TESTS_TESTING_POSTGRES_SERVER_H_
#define DISCERN_TESTS_TESTING_POSTGRES_SERVER_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace discern::testing {

class PostgresServer {
 public:
  struct Options {
    // Extra server settings ("name=value"), given to postgres as -c.
    std::vector<std::string> settings = {};
    // When set, the server runs in a private mount namespace with a tmpfs of
    // this size ("1m") mounted at tmpfs_dir() (for the full-disk tests: make a
    // tablespace there). Needs CAP_SYS_ADMIN; Start fails without.
    std::string tmpfs_size = "";
    // TLS (ssl=on) with a self-signed certificate for localhost / 127.0.0.1,
    // made with openssl (server_cert() is its file, for sslrootcert=), and a
    // second, unrelated one (other_cert(), for a failing verify-full).
    bool tls = false;
  };

  // A started server, or nullptr with `why` saying what failed.
  static std::unique_ptr<PostgresServer> Start(std::string* why,
                                               const Options& options);
  static std::unique_ptr<PostgresServer> Start(std::string* why) {
    return Start(why, Options());
  }
  ~PostgresServer();  // stops the server (immediate) and removes the directory

  PostgresServer(const PostgresServer&) = delete;
  PostgresServer& operator=(const PostgresServer&) = delete;

  // libpq URIs of database `db`: over the Unix socket, and over TCP.
  std::string Uri(const std::string& db) const;
  std::string TcpUri(const std::string& db) const;
  int port() const { return port_; }
  const std::string& socket_dir() const { return socket_dir_; }
  const std::string& dir() const { return dir_; }
  std::string tmpfs_dir() const { return dir_ + "/tmpfs"; }
  const std::string& bin_dir() const { return bin_dir_; }
  std::string server_cert() const { return dir_ + "/server.crt"; }
  std::string other_cert() const { return dir_ + "/other.crt"; }

  absl::Status CreateDatabase(const std::string& db);
  // Runs `sql` (one or more statements) in `db` as the superuser; the first
  // column of the last statement's rows, one per line.
  absl::StatusOr<std::string> Sql(const std::string& db,
                                  const std::string& sql) const;

  // pg_ctl stop -m fast (connections are closed, the server shuts down
  // cleanly) / -m immediate (like a crash), and start again on the same
  // directory and port.
  absl::Status Stop(bool immediate = false);
  absl::Status Restart();
  bool running() const { return running_; }

  // pg_dump of `db` into the file `path` (plain SQL) and its restore into a
  // database of that name made anew (DROP DATABASE ... WITH (FORCE): every
  // client's connection to it is closed, as in a real restore).
  absl::Status Dump(const std::string& db, const std::string& path) const;
  absl::Status RestoreReplacing(const std::string& db,
                                const std::string& path);

 private:
  PostgresServer() = default;
  absl::Status StartServer();
  void StartReaper();
  // Runs argv (as the server's user when `as_server_user`); output into
  // `output`; the exit status.
  int Run(const std::vector<std::string>& argv, bool as_server_user,
          std::string* output) const;

  std::string bin_dir_, dir_, data_dir_, socket_dir_, log_file_;
  std::vector<std::string> settings_;
  std::string tmpfs_size_;
  int port_ = 0;
  int uid_ = -1, gid_ = -1;  // the server's user when we are root
  bool running_ = false;
  int reaper_fd_ = -1;   // write end of the reaper's pipe
  int reaper_pid_ = -1;
};

// True when tests that need PostgreSQL must fail rather than skip (CI=true or
// DISCERN_REQUIRE_POSTGRES=1).
bool PostgresRequired();

}  // namespace discern::testing

// In a TEST body: GTEST_SKIP with `why`, or a failure under CI.
#define DISCERN_SKIP_OR_FAIL_WITHOUT_POSTGRES(why)                        \
  do {                                                                    \
    if (::discern::testing::PostgresRequired()) {                         \
      FAIL() << "PostgreSQL could not start (CI requires it): " << (why); \
    }                                                                     \
    GTEST_SKIP() << "PostgreSQL could not start here: " << (why);         \
  } while (0)

#endif  // DISCERN_TESTS_TESTING_POSTGRES_SERVER_H_
