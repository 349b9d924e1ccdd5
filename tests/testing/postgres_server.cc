// File: tests/testing/postgres_server.cc

#include "tests/testing/postgres_server.h"

#include <fcntl.h>
#include <grp.h>
#include <libpq-fe.h>
#include <netinet/in.h>
#include <pwd.h>
#include <sched.h>
#include <sys/mount.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace discern::testing {
namespace {

constexpr const char* kSuperuser = "discern_test";

std::string FindBinDir() {
  if (const char* env = std::getenv("DISCERN_PG_BINDIR"); env != nullptr)
    return env;
  std::error_code ec;
  std::string best;
  int best_version = -1;
  const std::filesystem::path root = "/usr/lib/postgresql";
  for (const auto& entry : std::filesystem::directory_iterator(root, ec)) {
    const std::string name = entry.path().filename().string();
    const int version = std::atoi(name.c_str());
    if (version > best_version &&
        std::filesystem::exists(entry.path() / "bin" / "initdb", ec)) {
      best_version = version;
      best = (entry.path() / "bin").string();
    }
  }
  return best;
}

int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return 0;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  int port = 0;
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
    port = ntohs(addr.sin_port);
  }
  close(fd);
  return port;
}

std::string ReadFileTail(const std::string& path, size_t max_bytes = 4000) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string s = ss.str();
  return s.size() > max_bytes ? s.substr(s.size() - max_bytes) : s;
}

}  // namespace

bool PostgresRequired() {
  const char* ci = std::getenv("CI");
  const char* req = std::getenv("DISCERN_REQUIRE_POSTGRES");
  return (ci != nullptr && std::string(ci) == "true") ||
         (req != nullptr && std::string(req) == "1");
}

int PostgresServer::Run(const std::vector<std::string>& argv,
                        bool as_server_user, std::string* output) const {
  const std::string out_path =
      absl::StrCat(dir_, "/cmd_", getpid(), "_", rand(), ".out");
  const pid_t pid = fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    const int fd = open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      dup2(fd, STDOUT_FILENO);
      dup2(fd, STDERR_FILENO);
      close(fd);
    }
    const int null_fd = open("/dev/null", O_RDONLY);
    if (null_fd >= 0) dup2(null_fd, STDIN_FILENO);
    if (as_server_user && !tmpfs_size_.empty()) {
      // A private mount namespace with a small tmpfs: the server started from
      // here (pg_ctl's postmaster) stays in it; the socket directory is on the
      // file system every namespace shares.
      const std::string mnt = dir_ + "/tmpfs";
      if (unshare(CLONE_NEWNS) != 0 ||
          mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0 ||
          mount("tmpfs", mnt.c_str(), "tmpfs", 0,
                absl::StrCat("size=", tmpfs_size_, ",mode=0700").c_str()) !=
              0) {
        fprintf(stderr, "cannot mount a tmpfs (needs CAP_SYS_ADMIN)\n");
        _exit(126);
      }
      if (uid_ >= 0 && chown(mnt.c_str(), uid_, gid_) != 0) _exit(126);
    }
    if (as_server_user && uid_ >= 0) {
      if (setgroups(0, nullptr) != 0 || setresgid(gid_, gid_, gid_) != 0 ||
          setresuid(uid_, uid_, uid_) != 0) {
        fprintf(stderr, "cannot become uid %d\n", uid_);
        _exit(126);
      }
    }
    // The server's user may not be able to enter the caller's working
    // directory.
    if (chdir(dir_.c_str()) != 0) _exit(126);
    std::vector<char*> args;
    std::vector<std::string> copy = argv;
    for (std::string& a : copy) args.push_back(a.data());
    args.push_back(nullptr);
    execv(args[0], args.data());
    fprintf(stderr, "cannot run %s\n", args[0]);
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  if (output != nullptr) *output = ReadFileTail(out_path);
  std::error_code ec;
  std::filesystem::remove(out_path, ec);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::unique_ptr<PostgresServer> PostgresServer::Start(std::string* why,
                                                      const Options& options) {
  std::unique_ptr<PostgresServer> pg(new PostgresServer());
  pg->bin_dir_ = FindBinDir();
  pg->settings_ = options.settings;
  pg->tmpfs_size_ = options.tmpfs_size;
  std::error_code ec;
  if (pg->bin_dir_.empty() ||
      !std::filesystem::exists(pg->bin_dir_ + "/pg_ctl", ec)) {
    *why =
        "no PostgreSQL programs (initdb, pg_ctl) in /usr/lib/postgresql/*/bin "
        "or DISCERN_PG_BINDIR; scripts/install_deps.sh installs the "
        "postgresql package";
    return nullptr;
  }
  char tmpl[] = "/tmp/discern_pg_XXXXXX";
  if (mkdtemp(tmpl) == nullptr) {
    *why = "mkdtemp failed";
    return nullptr;
  }
  pg->dir_ = tmpl;
  chmod(pg->dir_.c_str(), 0755);
  pg->data_dir_ = pg->dir_ + "/data";
  pg->socket_dir_ = pg->dir_ + "/sock";
  pg->log_file_ = pg->dir_ + "/server.log";
  std::filesystem::create_directories(pg->socket_dir_, ec);
  std::filesystem::create_directories(pg->dir_ + "/tmpfs", ec);
  if (geteuid() == 0) {
    const passwd* pw = getpwnam("postgres");
    if (pw == nullptr) pw = getpwnam("nobody");
    if (pw == nullptr) {
      *why = "running as root and neither user postgres nor nobody exists";
      return nullptr;
    }
    pg->uid_ = static_cast<int>(pw->pw_uid);
    pg->gid_ = static_cast<int>(pw->pw_gid);
    for (const std::string& d : {pg->socket_dir_, pg->dir_ + "/tmpfs"}) {
      if (chown(d.c_str(), pg->uid_, pg->gid_) != 0) {
        *why = absl::StrCat("cannot chown ", d);
        return nullptr;
      }
    }
    // The log file is written by the server's user.
    { std::ofstream(pg->log_file_).flush(); }
    if (chown(pg->log_file_.c_str(), pg->uid_, pg->gid_) != 0) {
      *why = "cannot chown the log file";
      return nullptr;
    }
    // The parent directory must be writable for initdb to create data/.
    if (chown(pg->dir_.c_str(), pg->uid_, pg->gid_) != 0) {
      *why = "cannot chown the directory";
      return nullptr;
    }
  }
  pg->port_ = FreePort();
  if (pg->port_ == 0) {
    *why = "no free port on 127.0.0.1";
    return nullptr;
  }
  std::string out;
  const int rc = pg->Run({pg->bin_dir_ + "/initdb", "-D", pg->data_dir_, "-U",
                          kSuperuser, "--auth=trust", "-E", "UTF8",
                          "--locale=C", "--no-sync"},
                         /*as_server_user=*/true, &out);
  if (rc != 0) {
    *why = absl::StrCat("initdb failed (exit ", rc, "): ", out);
    return nullptr;
  }
  if (options.tls) {
    for (const char* name : {"server", "other"}) {
      const int tls_rc = pg->Run(
          {"/usr/bin/openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes",
           "-days", "2", "-subj", "/CN=localhost", "-addext",
           "subjectAltName=DNS:localhost,IP:127.0.0.1", "-keyout",
           absl::StrCat(pg->dir_, "/", name, ".key"), "-out",
           absl::StrCat(pg->dir_, "/", name, ".crt")},
          /*as_server_user=*/true, &out);
      if (tls_rc != 0) {
        *why = absl::StrCat("openssl req failed (exit ", tls_rc, "): ", out);
        return nullptr;
      }
    }
    chmod((pg->dir_ + "/server.key").c_str(), 0600);
    pg->settings_.push_back("ssl=on");
    pg->settings_.push_back("ssl_cert_file=" + pg->dir_ + "/server.crt");
    pg->settings_.push_back("ssl_key_file=" + pg->dir_ + "/server.key");
  }
  pg->StartReaper();
  if (absl::Status s = pg->StartServer(); !s.ok()) {
    *why = std::string(s.message());
    return nullptr;
  }
  return pg;
}

void PostgresServer::StartReaper() {
  // A process (setsid: its own process group) that waits for this one to go (the pipe's
  // write end closes with the last process holding it, however it ended: a
  // crash, ctest's timeout kill), then stops the server (SIGQUIT: immediate
  // shutdown) and removes the directory, so that no server outlives its test.
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) return;
  const std::string script = absl::StrCat(
      "cat >/dev/null; pid=$(head -n1 '", data_dir_,
      "/postmaster.pid' 2>/dev/null); if [ -n \"$pid\" ]; then kill -QUIT "
      "\"$pid\" 2>/dev/null; sleep 2; fi; umount -l '", dir_,
      "/tmpfs' 2>/dev/null; rm -rf '", dir_, "'");
  const pid_t pid = fork();
  if (pid == 0) {
    setsid();
    dup2(fds[0], STDIN_FILENO);  // dup2 clears FD_CLOEXEC on the copy
    const int null_fd = open("/dev/null", O_WRONLY);
    if (null_fd >= 0) {
      dup2(null_fd, STDOUT_FILENO);
      dup2(null_fd, STDERR_FILENO);
    }
    execl("/bin/sh", "sh", "-c", script.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  close(fds[0]);
  if (pid < 0) {
    close(fds[1]);
    return;
  }
  reaper_fd_ = fds[1];
  reaper_pid_ = pid;
}

absl::Status PostgresServer::StartServer() {
  std::vector<std::string> settings = {
      "listen_addresses=127.0.0.1",
      absl::StrCat("port=", port_),
      absl::StrCat("unix_socket_directories=", socket_dir_),
      "max_connections=100",
      "fsync=on",
      "synchronous_commit=on",
      "log_min_messages=warning",
      "log_connections=off",
  };
  settings.insert(settings.end(), settings_.begin(), settings_.end());
  std::string opts;
  for (const std::string& s : settings) absl::StrAppend(&opts, " -c ", s);
  std::string out;
  const int rc =
      Run({bin_dir_ + "/pg_ctl", "-D", data_dir_, "-l", log_file_, "-w", "-t",
           "60", "-o", opts, "start"},
          /*as_server_user=*/true, &out);
  if (rc != 0) {
    return absl::UnavailableError(absl::StrCat(
        "pg_ctl start failed (exit ", rc, "): ", out, "\nserver log:\n",
        ReadFileTail(log_file_)));
  }
  running_ = true;
  return absl::OkStatus();
}

PostgresServer::~PostgresServer() {
  if (running_) (void)Stop(/*immediate=*/true);
  std::error_code ec;
  if (!dir_.empty()) {
    umount2((dir_ + "/tmpfs").c_str(), MNT_DETACH);
    std::filesystem::remove_all(dir_, ec);
  }
  if (reaper_fd_ >= 0) close(reaper_fd_);  // the reaper finds nothing left
  if (reaper_pid_ > 0) waitpid(reaper_pid_, nullptr, 0);
}

std::string PostgresServer::Uri(const std::string& db) const {
  return absl::StrCat("postgresql:///", db, "?host=", socket_dir_,
                      "&port=", port_, "&user=", kSuperuser);
}

std::string PostgresServer::TcpUri(const std::string& db) const {
  return absl::StrCat("postgresql://", kSuperuser, "@127.0.0.1:", port_, "/",
                      db);
}

absl::StatusOr<std::string> PostgresServer::Sql(const std::string& db,
                                                const std::string& sql) const {
  PGconn* c = PQconnectdb(Uri(db).c_str());
  if (PQstatus(c) != CONNECTION_OK) {
    std::string msg = PQerrorMessage(c);
    PQfinish(c);
    return absl::UnavailableError(absl::StrCat("connect: ", msg));
  }
  PGresult* r = PQexec(c, sql.c_str());
  const ExecStatusType st = PQresultStatus(r);
  std::string out;
  absl::Status status;
  if (st == PGRES_TUPLES_OK) {
    for (int i = 0; i < PQntuples(r); ++i) {
      if (i > 0) out += "\n";
      out += PQgetvalue(r, i, 0);
    }
  } else if (st != PGRES_COMMAND_OK) {
    status = absl::InternalError(
        absl::StrCat(sql.substr(0, 80), ": ", PQresultErrorMessage(r)));
  }
  PQclear(r);
  PQfinish(c);
  if (!status.ok()) return status;
  return out;
}

absl::Status PostgresServer::CreateDatabase(const std::string& db) {
  return Sql("postgres", absl::StrCat("CREATE DATABASE \"", db, "\"")).status();
}

absl::Status PostgresServer::Stop(bool immediate) {
  std::string out;
  const int rc = Run({bin_dir_ + "/pg_ctl", "-D", data_dir_, "-w", "-t", "60",
                      "-m", immediate ? "immediate" : "fast", "stop"},
                     /*as_server_user=*/true, &out);
  if (rc != 0) {
    return absl::InternalError(
        absl::StrCat("pg_ctl stop failed (exit ", rc, "): ", out));
  }
  running_ = false;
  return absl::OkStatus();
}

absl::Status PostgresServer::Restart() {
  if (running_) {
    if (absl::Status s = Stop(); !s.ok()) return s;
  }
  return StartServer();
}

absl::Status PostgresServer::Dump(const std::string& db,
                                  const std::string& path) const {
  std::string out;
  const int rc = Run({bin_dir_ + "/pg_dump", "-h", socket_dir_, "-p",
                      std::to_string(port_), "-U", kSuperuser, "-f", path, db},
                     /*as_server_user=*/false, &out);
  if (rc != 0)
    return absl::InternalError(absl::StrCat("pg_dump failed: ", out));
  return absl::OkStatus();
}

absl::Status PostgresServer::RestoreReplacing(const std::string& db,
                                              const std::string& path) {
  if (absl::Status s =
          Sql("postgres", absl::StrCat("DROP DATABASE \"", db, "\" WITH (FORCE)"))
              .status();
      !s.ok()) {
    return s;
  }
  if (absl::Status s = CreateDatabase(db); !s.ok()) return s;
  std::string out;
  const int rc = Run({bin_dir_ + "/psql", "-X", "-q", "-v", "ON_ERROR_STOP=1",
                      "-h", socket_dir_, "-p", std::to_string(port_), "-U",
                      kSuperuser, "-d", db, "-f", path},
                     /*as_server_user=*/false, &out);
  if (rc != 0)
    return absl::InternalError(absl::StrCat("psql restore failed: ", out));
  return absl::OkStatus();
}

}  // namespace discern::testing
