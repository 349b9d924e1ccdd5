// File: tests/testing/server_process.h
//
// A discern-server child process for the tests that run the binary: its stdout
// on a pipe (for the "listening on" line), SIGKILL on destruction unless it was
// waited for.
//
//   ServerProcess server(DISCERN_SERVER_BINARY, {"--port=0", "--model_store=..."});
//   const std::string address = server.WaitForAddress();  // "127.0.0.1:PORT"
//   server.Signal(SIGTERM);
//   EXPECT_EQ(server.Wait(absl::Seconds(10)), 0);

#ifndef DISCERN_TESTS_TESTING_SERVER_PROCESS_H_
#define DISCERN_TESTS_TESTING_SERVER_PROCESS_H_

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <regex>
#include <string>
#include <utility>
#include <vector>

#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace discern::testing {

class ServerProcess {
 public:
  // `env` entries ("NAME", "value") are set in the child only. With
  // `stderr_path`, the child's stderr (its JSON log) goes to that file.
  ServerProcess(std::string binary, const std::vector<std::string>& args,
                const std::vector<std::pair<std::string, std::string>>& env = {},
                const std::string& stderr_path = "") {
    int out[2];
    if (pipe(out) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      for (const auto& [name, value] : env) {
        setenv(name.c_str(), value.c_str(), 1);
      }
      dup2(out[1], STDOUT_FILENO);
      close(out[0]);
      close(out[1]);
      if (!stderr_path.empty()) {
        const int fd =
            open(stderr_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
        if (fd >= 0) {
          dup2(fd, STDERR_FILENO);
          close(fd);
        }
      }
      std::vector<char*> argv;
      argv.push_back(binary.data());
      std::vector<std::string> copy = args;
      for (std::string& a : copy) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(binary.c_str(), argv.data());
      _exit(127);
    }
    close(out[1]);
    stdout_ = fdopen(out[0], "r");
  }
  ~ServerProcess() {
    if (pid_ > 0 && !waited_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (stdout_ != nullptr) fclose(stdout_);
  }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  // The address from "discern-server listening on HOST:PORT", or "" when the
  // process ends first.
  std::string WaitForAddress() {
    char line[512];
    const std::regex pattern(
        "^discern-server listening on (127\\.0\\.0\\.1:[0-9]+)\n?$");
    while (stdout_ != nullptr &&
           fgets(line, sizeof(line), stdout_) != nullptr) {
      std::cmatch m;
      if (std::regex_match(line, m, pattern)) return m[1].str();
    }
    return "";
  }
  // After WaitForAddress, with --metrics_port=0: "HOST:PORT" of the metrics
  // endpoint from "discern-server metrics on HOST:PORT", or "".
  std::string WaitForMetricsAddress() {
    char line[512];
    const std::regex pattern("^discern-server metrics on ([0-9.]+:[0-9]+)\n?$");
    while (stdout_ != nullptr &&
           fgets(line, sizeof(line), stdout_) != nullptr) {
      std::cmatch m;
      if (std::regex_match(line, m, pattern)) return m[1].str();
    }
    return "";
  }

  pid_t pid() const { return pid_; }
  void Signal(int sig) { kill(pid_, sig); }

  // The exit status (128 + signal for a signal), or -1 when it does not exit
  // within `timeout`.
  int Wait(absl::Duration timeout) {
    const absl::Time end = absl::Now() + timeout;
    while (absl::Now() < end) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        waited_ = true;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      absl::SleepFor(absl::Milliseconds(20));
    }
    return -1;
  }

 private:
  pid_t pid_ = -1;
  FILE* stdout_ = nullptr;
  bool waited_ = false;
};

}  // namespace discern::testing

#endif  // DISCERN_TESTS_TESTING_SERVER_PROCESS_H_
