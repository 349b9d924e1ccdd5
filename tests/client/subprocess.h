// File: tests/client/subprocess.h
//
// Child processes for the client's end-to-end tests: run discern-client and
// collect its exit code and output, and start discern-server on a free loopback
// port (--port 0), reading the address it prints.

#ifndef DISCERN_TESTS_CLIENT_SUBPROCESS_H_
#define DISCERN_TESTS_CLIENT_SUBPROCESS_H_

#include <memory>
#include <string>
#include <vector>

namespace discern::client::testing {

struct RunResult {
  int exit_code =
      -1;  // the child's exit status; 128 + N when killed by signal N
  std::string out;
  std::string err;
};

// Runs argv[0] with the arguments, waits (at most timeout_s, then SIGKILL) and
// returns its output.
RunResult RunProcess(const std::vector<std::string>& argv, int timeout_s = 120);

class ServerProcess {
 public:
  // Starts `binary` with --port 0 --model_store :memory: --metrics_port 0 plus
  // `flags`, and waits (at most 60 s) for its "listening on" line. Returns
  // nullptr (with the reason in *error) when it does not start.
  static std::unique_ptr<ServerProcess> Start(
      const std::string& binary, const std::vector<std::string>& flags,
      std::string* error);
  ~ServerProcess();  // SIGTERM, then SIGKILL after 10 s

  const std::string& address() const { return address_; }  // "127.0.0.1:PORT"
  int metrics_port() const { return metrics_port_; }
  // GET /metrics, or "" when the endpoint does not answer.
  std::string Metrics() const;

 private:
  ServerProcess() = default;
  int pid_ = -1;
  int stdout_fd_ =
      -1;  // kept open so that a late line on stdout never meets a closed pipe
  std::string address_;
  int metrics_port_ = 0;
};

// The sum of the Prometheus samples of `metric` whose labels contain
// `label_filter` (e.g. method="StreamAnalyze").
double SumSamples(const std::string& metrics_text, const std::string& metric,
                  const std::string& label_filter);

// A TCP port on 127.0.0.1 that nothing listens on (bound, then released).
int UnusedPort();

}  // namespace discern::client::testing

#endif  // DISCERN_TESTS_CLIENT_SUBPROCESS_H_
