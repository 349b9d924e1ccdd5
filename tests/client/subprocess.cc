#include "tests/client/subprocess.h"

#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <thread>

#include "httplib.h"

namespace discern::client::testing {
namespace {

using Clock = std::chrono::steady_clock;

std::vector<char*> Argv(const std::vector<std::string>& args) {
  std::vector<char*> out;
  for (const std::string& a : args) out.push_back(const_cast<char*>(a.c_str()));
  out.push_back(nullptr);
  return out;
}

int WaitExit(int pid, int timeout_s) {
  const Clock::time_point end = Clock::now() + std::chrono::seconds(timeout_s);
  int status = 0;
  while (true) {
    const int r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) break;
    if (r < 0) return -1;
    if (Clock::now() > end) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

}  // namespace

RunResult RunProcess(const std::vector<std::string>& argv, int timeout_s) {
  RunResult result;
  int out_pipe[2], err_pipe[2];
  if (::pipe(out_pipe) != 0 || ::pipe(err_pipe) != 0) return result;
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(out_pipe[1], STDOUT_FILENO);
    ::dup2(err_pipe[1], STDERR_FILENO);
    ::close(out_pipe[0]);
    ::close(err_pipe[0]);
    std::vector<char*> args = Argv(argv);
    ::execv(args[0], args.data());
    std::_Exit(127);
  }
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  const Clock::time_point end = Clock::now() + std::chrono::seconds(timeout_s);
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  int open_fds = 2;
  char buffer[65536];
  while (open_fds > 0 && Clock::now() < end) {
    if (::poll(fds, 2, 200) <= 0) continue;
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR)))
        continue;
      const ssize_t n = ::read(fds[i].fd, buffer, sizeof(buffer));
      if (n <= 0) {
        ::close(fds[i].fd);
        fds[i].fd = -1;
        --open_fds;
      } else {
        (i == 0 ? result.out : result.err)
            .append(buffer, static_cast<size_t>(n));
      }
    }
  }
  for (pollfd& f : fds) {
    if (f.fd >= 0) ::close(f.fd);
  }
  result.exit_code = WaitExit(pid, open_fds > 0 ? 0 : timeout_s);
  return result;
}

std::unique_ptr<ServerProcess> ServerProcess::Start(
    const std::string& binary, const std::vector<std::string>& flags,
    std::string* error) {
  std::vector<std::string> args{binary, "--port=0",
                                "--model_store=:memory:", "--metrics_port=0",
                                "--log_level=warning"};
  args.insert(args.end(), flags.begin(), flags.end());
  int out_pipe[2];
  if (::pipe(out_pipe) != 0) {
    *error = "pipe failed";
    return nullptr;
  }
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(out_pipe[1], STDOUT_FILENO);
    const int devnull = ::open("/dev/null", O_WRONLY);
    if (devnull >= 0) ::dup2(devnull, STDERR_FILENO);
    ::close(out_pipe[0]);
    std::vector<char*> argv = Argv(args);
    ::execv(argv[0], argv.data());
    std::_Exit(127);
  }
  ::close(out_pipe[1]);
  auto server = std::unique_ptr<ServerProcess>(new ServerProcess);
  server->pid_ = pid;
  std::string text;
  const Clock::time_point end = Clock::now() + std::chrono::seconds(60);
  pollfd fd{out_pipe[0], POLLIN, 0};
  while (Clock::now() < end && server->metrics_port_ == 0) {
    if (::poll(&fd, 1, 200) <= 0) continue;
    char buffer[4096];
    const ssize_t n = ::read(out_pipe[0], buffer, sizeof(buffer));
    if (n <= 0) break;
    text.append(buffer, static_cast<size_t>(n));
    std::istringstream lines(text);
    for (std::string line; std::getline(lines, line);) {
      constexpr char kListening[] = "discern-server listening on ";
      constexpr char kMetrics[] = "discern-server metrics on ";
      if (line.rfind(kListening, 0) == 0)
        server->address_ = line.substr(sizeof(kListening) - 1);
      if (line.rfind(kMetrics, 0) == 0) {
        const std::string hp = line.substr(sizeof(kMetrics) - 1);
        server->metrics_port_ = std::atoi(hp.substr(hp.rfind(':') + 1).c_str());
      }
    }
  }
  server->stdout_fd_ = out_pipe[0];
  if (server->address_.empty() || server->metrics_port_ == 0) {
    *error = "discern-server did not print its addresses; stdout was: " + text;
    return nullptr;
  }
  return server;
}

ServerProcess::~ServerProcess() {
  if (pid_ <= 0) return;
  ::kill(pid_, SIGTERM);
  WaitExit(pid_, 10);
  if (stdout_fd_ >= 0) ::close(stdout_fd_);
}

std::string ServerProcess::Metrics() const {
  httplib::Client client("127.0.0.1", metrics_port_);
  client.set_connection_timeout(5);
  client.set_read_timeout(5);
  httplib::Result response = client.Get("/metrics");
  if (!response || response->status != 200) return "";
  return response->body;
}

double SumSamples(const std::string& metrics_text, const std::string& metric,
                  const std::string& label_filter) {
  double sum = 0.0;
  std::istringstream lines(metrics_text);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind(metric + "{", 0) != 0 ||
        line.find(label_filter) == std::string::npos)
      continue;
    sum += std::atof(line.substr(line.rfind(' ') + 1).c_str());
  }
  return sum;
}

int UnusedPort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = 0;
  socklen_t length = sizeof(address);
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length) == 0) {
    port = ntohs(address.sin_port);
  }
  ::close(fd);
  return port;
}

}  // namespace discern::client::testing
